//! Where a URDF's mesh files are: `package://`, `file://` and relative URIs resolved as ROS
//! tools resolve them.

use std::path::{Path, PathBuf};

/// What to do with a mesh that cannot be found or read.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MissingMeshes {
    /// Loading the robot fails with an error naming the file, the link and the URI (default).
    #[default]
    Error,
    /// A warning, and the link's bounding capsule from its inertia stands in for the mesh.
    Warn,
}

/// How the mesh URIs of one URDF are resolved:
///
/// - `package://NAME/rest`: in each of `package_dirs` in order (a directory is the package
///   `NAME` if its folder is named `NAME`, or holds it as `dir/NAME`), then likewise in each
///   directory of `ROS_PACKAGE_PATH` ([`MeshPaths::with_ros_package_path`]);
/// - `file:///abs/path`: that absolute path;
/// - anything else: a path relative to the URDF's folder (or absolute).
///
/// # Examples
///
/// ```
/// use nullspace::model::MeshPaths;
///
/// let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/panda");
/// let urdf_dir = format!("{dir}/example-robot-data/robots/panda_description/urdf");
/// let paths = MeshPaths::new(&urdf_dir).package_dir(dir);
/// let uri = "package://example-robot-data/robots/panda_description/meshes/collision/link3.stl";
/// let file = paths.resolve(uri)?;
/// assert!(file.ends_with("panda_description/meshes/collision/link3.stl"));
/// assert_eq!(paths.resolve("../meshes/collision/link3.stl")?, urdf_dir.clone() + "/../meshes/collision/link3.stl");
/// assert!(paths.resolve("package://no_such_package/a.stl").is_err());
/// # Ok::<(), String>(())
/// ```
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshPaths {
    /// Folder of the URDF file: the base of relative URIs.
    pub urdf_dir: PathBuf,
    /// Directories searched for `package://` URIs, in order (the scene's
    /// `[robot] package_dirs`, then `ROS_PACKAGE_PATH`).
    pub package_dirs: Vec<PathBuf>,
    /// What a mesh that cannot be found or read becomes.
    pub missing: MissingMeshes,
}

impl MeshPaths {
    /// Relative URIs from `urdf_dir`, no package directory, missing meshes are errors.
    pub fn new(urdf_dir: impl Into<PathBuf>) -> Self {
        Self {
            urdf_dir: urdf_dir.into(),
            ..Self::default()
        }
    }

    /// Also searches `dir` for packages (after those already given).
    pub fn package_dir(mut self, dir: impl Into<PathBuf>) -> Self {
        self.package_dirs.push(dir.into());
        self
    }

    /// Also searches the directories of the `ROS_PACKAGE_PATH` environment variable (after
    /// those already given), if it is set.
    pub fn with_ros_package_path(self) -> Self {
        match std::env::var_os("ROS_PACKAGE_PATH") {
            Some(value) => self.with_package_path(&value),
            None => self,
        }
    }

    /// Also searches the directories of `value`, a `:`-separated list as in
    /// `ROS_PACKAGE_PATH` (empty entries skipped).
    pub fn with_package_path(mut self, value: &std::ffi::OsStr) -> Self {
        let dirs = std::env::split_paths(value).filter(|d| !d.as_os_str().is_empty());
        self.package_dirs.extend(dirs);
        self
    }

    /// The same paths with `missing` as the policy for meshes that cannot be found.
    pub fn missing(mut self, missing: MissingMeshes) -> Self {
        self.missing = missing;
        self
    }

    /// The file a mesh URI names. A `package://` URI whose package is in no directory is an
    /// error listing the directories searched; the file itself need not exist.
    pub fn resolve(&self, uri: &str) -> Result<PathBuf, String> {
        if let Some(rest) = uri.strip_prefix("package://") {
            return self.resolve_package(rest);
        }
        if let Some(abs) = uri.strip_prefix("file://") {
            return Ok(PathBuf::from(abs));
        }
        if uri.contains("://") {
            return Err("unsupported URI scheme (package://, file:// or a path)".into());
        }
        Ok(self.urdf_dir.join(uri))
    }

    /// The existing file a mesh URI names: [`MeshPaths::resolve`], and an error when no file
    /// is there.
    pub fn find(&self, uri: &str) -> Result<PathBuf, String> {
        let path = self.resolve(uri)?;
        if path.is_file() {
            Ok(path)
        } else {
            Err(format!("{}: no such file", path.display()))
        }
    }

    /// `NAME/rest` of a `package://` URI in the first package directory that has `NAME`.
    fn resolve_package(&self, rest: &str) -> Result<PathBuf, String> {
        let (name, rel) = rest
            .split_once('/')
            .filter(|(n, r)| !n.is_empty() && !r.is_empty())
            .ok_or("a package:// URI needs a package name and a path: package://NAME/path")?;
        for dir in &self.package_dirs {
            if let Some(package) = package_in(dir, name) {
                return Ok(package.join(rel));
            }
        }
        let searched: Vec<String> = self
            .package_dirs
            .iter()
            .map(|d| d.display().to_string())
            .collect();
        Err(format!(
            "package '{name}' not found in [robot] package_dirs or ROS_PACKAGE_PATH (searched: {})",
            if searched.is_empty() {
                "none given".to_string()
            } else {
                searched.join(", ")
            }
        ))
    }
}

/// Package `name` in `dir`: `dir` itself if its folder is named `name`, else `dir/name` if
/// it is a directory.
fn package_in(dir: &Path, name: &str) -> Option<PathBuf> {
    if dir.file_name().is_some_and(|f| f == name) && dir.is_dir() {
        return Some(dir.to_path_buf());
    }
    let inner = dir.join(name);
    inner.is_dir().then_some(inner)
}
