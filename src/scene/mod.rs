//! Scenes: the scene file schema, its loading and validation, and the run loop.

mod file;

pub use file::{apply_override, deserialize, parse_toml, read_toml, SceneError};
