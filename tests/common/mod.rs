//! Shared helpers of the integration tests.
#![allow(dead_code)]

pub mod alloc;
pub mod plant;
pub mod press;
pub mod rrd;
pub mod viewer;

use nalgebra::{DVector, Isometry3, Translation3, UnitQuaternion, Vector3};
use nullspace::model::RobotModel;
use std::f64::consts::PI;

/// Runs the `scene` binary with `args` from the repository root.
pub fn scene(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_scene"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("scene binary runs")
}

/// [`scene`] that must succeed: panics with the binary's stderr otherwise.
pub fn scene_ok(args: &[&str]) -> std::process::Output {
    let out = scene(args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Path of a file in the repository.
pub fn repo(path: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

/// The LWR model to its tool point.
pub fn lwr() -> RobotModel {
    RobotModel::from_urdf_file(repo("robots/lwr4.urdf"), "tool").expect("LWR URDF loads")
}

/// The Franka Panda of `robots/panda/` (example-robot-data 6.0.0) to its tool centre point,
/// with its collision meshes (`package://` from `robots/panda`).
pub fn panda() -> RobotModel {
    let dir = repo("robots/panda");
    let urdf = dir.join("example-robot-data/robots/panda_description/urdf/panda.urdf");
    let paths =
        nullspace::model::MeshPaths::new(urdf.parent().expect("urdf dir")).package_dir(&dir);
    RobotModel::from_urdf_file_with_meshes(&urdf, "panda_hand_tcp", &paths).expect("Panda loads")
}

/// Franka's "ready" pose of the Panda.
pub fn panda_ready() -> DVector<f64> {
    DVector::from_vec(vec![0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
}

/// The branched test arm to its tool.
pub fn arm() -> RobotModel {
    RobotModel::from_urdf_file(repo("tests/fixtures/arm_branch.urdf"), "tool")
        .expect("fixture loads")
}

/// The test arm whose joint frames are turned by quarter and half turns (modified-DH style),
/// to its tool.
pub fn turned_arm() -> RobotModel {
    RobotModel::from_urdf_file(repo("tests/fixtures/turned_arm.urdf"), "tool")
        .expect("fixture loads")
}

/// A small deterministic generator (SplitMix64), so that tests need no `rand`.
pub struct Rng(pub u64);

impl Rng {
    pub fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in `[lo, hi]`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// A pose at a distance in `r` from `centre` in a uniformly drawn direction (normalized
    /// from the cube `[-1, 1]³`), turned by a rotation vector from `[-3, 3]³`.
    pub fn pose_around(&mut self, centre: Vector3<f64>, r: (f64, f64)) -> Isometry3<f64> {
        let dir = Vector3::new(
            self.range(-1.0, 1.0),
            self.range(-1.0, 1.0),
            self.range(-1.0, 1.0),
        );
        let p = centre + dir.normalize() * self.range(r.0, r.1);
        let axis = Vector3::new(
            self.range(-1.0, 1.0),
            self.range(-1.0, 1.0),
            self.range(-1.0, 1.0),
        );
        Isometry3::from_parts(
            Translation3::from(p),
            UnitQuaternion::from_scaled_axis(axis * 3.0),
        )
    }

    /// A vector of `n` values uniform in `[-a, a]`.
    pub fn vector(&mut self, n: usize, a: f64) -> DVector<f64> {
        DVector::from_fn(n, |_, _| self.range(-a, a))
    }

    /// A configuration within the joint limits (continuous joints within ±π).
    pub fn config(&mut self, model: &RobotModel) -> DVector<f64> {
        DVector::from_fn(model.nv(), |i, _| {
            let l = &model.joints[i].limits;
            self.range(l.lower.max(-PI), l.upper.min(PI))
        })
    }
}

/// A scratch directory for one test binary's outputs (`tag` keeps binaries apart).
pub fn scratch(tag: &str) -> std::path::PathBuf {
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(tag);
    std::fs::create_dir_all(&d).expect("test output directory");
    d
}

/// The summary of a recording, read back in Rust with Rerun's own decoder ([`rrd::read_rrd`]):
/// entities with their row counts, components and time ranges.
pub fn read_rrd(file: &std::path::Path) -> serde_json::Value {
    rrd::read_rrd(file)
}

/// The same summary from Rerun's Python SDK (`tests/read_rrd.py`, rerun-sdk 0.36.3 from
/// `.ci/requirements.txt`), as a cross-check of the Rust reader. Only when asked for with
/// `NULLSPACE_PYTHON_CROSSCHECK=1` (what `.ci/run` sets after installing the packages), so
/// that `cargo test` never depends on whatever Python a machine has; `None`, with a printed
/// notice, otherwise. Asked for, the packages must be there.
pub fn read_rrd_python(file: &std::path::Path) -> Option<serde_json::Value> {
    if std::env::var_os("NULLSPACE_PYTHON_CROSSCHECK").is_none_or(|v| v != "1") {
        // Written to the process's stderr, not through `eprintln!`, so that the test
        // harness's output capture does not hide the notice of a passing test.
        use std::io::Write as _;
        let _ = writeln!(
            std::io::stderr(),
            "NOTICE: Python cross-check of {} skipped: set NULLSPACE_PYTHON_CROSSCHECK=1 with \
             rerun-sdk 0.36.3 and pyarrow installed (pip install -r .ci/requirements.txt; \
             .ci/run does both)",
            file.display()
        );
        return None;
    }
    let out = std::process::Command::new("python3")
        .arg(repo("tests/read_rrd.py"))
        .arg(file)
        .output()
        .expect("NULLSPACE_PYTHON_CROSSCHECK=1 needs python3");
    assert!(
        out.status.success(),
        "read_rrd.py failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    Some(serde_json::from_slice(&out.stdout).expect("read_rrd.py prints JSON"))
}
