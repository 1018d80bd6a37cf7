//! Scenes: the scene file schema, its loading and validation, and the run loop.

mod file;
mod path;

pub use file::{apply_override, deserialize, parse_toml, read_toml, SceneError};
pub use path::{Keyframe, KeyframePath};
