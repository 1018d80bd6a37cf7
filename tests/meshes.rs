//! Robots from their own description: mesh URIs resolved as ROS tools resolve them, meshes
//! of every format loaded with their URDF scale, engine colliders from them (issue 17).

mod common;

use std::path::{Path, PathBuf};

use nalgebra::{Point3, Vector3};
use nullspace::model::{Geometry, MeshData, MeshPaths, MissingMeshes, ModelError, RobotModel};
use nullspace::scene::Scene;
use nullspace::sim::{EngineConfig, MeshCollision, SimWorld};

fn fixtures() -> PathBuf {
    common::repo("tests/fixtures/meshes")
}

/// The mesh test arm with its meshes resolved from the fixture folder.
fn mesh_arm(missing: MissingMeshes) -> Result<RobotModel, ModelError> {
    let dir = fixtures();
    let paths = MeshPaths::new(&dir).package_dir(&dir).missing(missing);
    RobotModel::from_urdf_file_with_meshes(dir.join("mesh_arm.urdf"), "tool", &paths)
}

fn bounds(mesh: &MeshData) -> (Vector3<f64>, Vector3<f64>) {
    let lo = mesh
        .vertices
        .iter()
        .fold(Vector3::repeat(f64::MAX), |a, p| a.inf(&p.coords));
    let hi = mesh
        .vertices
        .iter()
        .fold(Vector3::repeat(f64::MIN), |a, p| a.sup(&p.coords));
    (lo, hi)
}

/// The 0.1 × 0.2 × 0.3 m box in STL (binary and ASCII), OBJ and COLLADA: 12 triangles, the
/// same bounds in every format, and the URDF scale applied per axis.
#[test]
fn every_format_loads_with_its_scale() {
    let half = Vector3::new(0.05, 0.1, 0.15);
    for file in ["box_binary.stl", "box_ascii.stl", "box.obj", "box.dae"] {
        let path = fixtures().join(file);
        let mesh = MeshData::load(&path, &Vector3::repeat(1.0)).expect(file);
        assert_eq!(mesh.triangles.len(), 12, "{file}");
        let (lo, hi) = bounds(&mesh);
        assert!(
            (hi - half).amax() < 1e-6 && (lo + half).amax() < 1e-6,
            "{file}: {lo} {hi}"
        );
        let scaled = MeshData::load(&path, &Vector3::new(2.0, 1.0, 0.5)).unwrap();
        let (_, hi) = bounds(&scaled);
        let want = Vector3::new(0.1, 0.1, 0.075);
        assert!((hi - want).amax() < 1e-6, "{file} scaled: {hi}");
    }
    let e = MeshData::load(fixtures().join("mesh_arm.toml"), &Vector3::repeat(1.0)).unwrap_err();
    assert!(!e.is_empty());
}

/// `package://` in a directory that holds the package, in the package directory itself, and
/// through a `ROS_PACKAGE_PATH`-style list, the first match winning; relative to the URDF;
/// `file://` absolute.
#[test]
fn uris_resolve_as_ros_tools_do() {
    let dir = fixtures();
    let uri = "package://pkg_a/meshes/box.stl";
    let want = dir.join("pkg_a/meshes/box.stl");
    let holds = MeshPaths::new("/nowhere").package_dir(&dir);
    assert_eq!(holds.resolve(uri).unwrap(), want);
    let is = MeshPaths::new("/nowhere").package_dir(dir.join("pkg_a"));
    assert_eq!(is.resolve(uri).unwrap(), want);
    let list = std::env::join_paths([Path::new("/no/such/dir"), &dir]).unwrap();
    let ros = MeshPaths::new("/nowhere").with_package_path(&list);
    assert_eq!(ros.package_dirs.len(), 2);
    assert_eq!(ros.resolve(uri).unwrap(), want);
    // The scene's directories come first.
    let both = MeshPaths::new("/nowhere")
        .package_dir(dir.join("pkg_a"))
        .with_package_path(&list);
    assert_eq!(both.resolve(uri).unwrap(), want);
    assert_eq!(
        holds.resolve("box.obj").unwrap(),
        PathBuf::from("/nowhere/box.obj")
    );
    assert_eq!(
        holds.resolve("file:///abs/box.obj").unwrap(),
        PathBuf::from("/abs/box.obj")
    );
}

#[test]
fn unresolvable_uris_are_errors_that_say_why() {
    let paths = MeshPaths::new("/u").package_dir("/no/such/dir");
    let e = paths.resolve("package://pkg_b/m.stl").unwrap_err();
    assert!(e.contains("pkg_b") && e.contains("/no/such/dir"), "{e}");
    assert!(MeshPaths::new("/u")
        .resolve("package://pkg_b/m.stl")
        .unwrap_err()
        .contains("none given"));
    assert!(paths.resolve("package://only_a_name").is_err());
    assert!(paths
        .resolve("http://example.invalid/m.stl")
        .unwrap_err()
        .contains("scheme"));
}

/// The mesh arm's collision meshes load (package STL scaled, relative OBJ); a missing one is
/// an error naming the file, the link and the URI, or with `warn` a warning and the link's
/// bounding capsule; a missing visual mesh is a warning with `warn`.
#[test]
fn a_missing_mesh_is_an_error_or_a_stand_in() {
    let model = mesh_arm(MissingMeshes::Error).unwrap();
    assert_eq!(model.nv(), 3);
    let loaded = |g: &Geometry| matches!(g, Geometry::Mesh { data: Some(_), .. });
    assert_eq!(model.collisions.len(), 2);
    assert!(model.collisions.iter().all(|c| loaded(&c.geometry)));
    assert!(model.mesh_paths.is_some());
    // No package directory: the package is not found.
    let dir = fixtures();
    let urdf = dir.join("mesh_arm.urdf");
    let e =
        RobotModel::from_urdf_file_with_meshes(&urdf, "tool", &MeshPaths::new(&dir)).unwrap_err();
    let m = e.to_string();
    assert!(matches!(e, ModelError::Mesh { .. }), "{m}");
    assert!(
        m.contains("mesh_arm.urdf")
            && m.contains("link1")
            && m.contains("package://pkg_a/meshes/box.stl"),
        "{m}"
    );
    let warn = MeshPaths::new(&dir).missing(MissingMeshes::Warn);
    let model = RobotModel::from_urdf_file_with_meshes(&urdf, "tool", &warn).unwrap();
    assert_eq!(model.warnings.len(), 2, "{:?}", model.warnings);
    assert!(model.warnings[0].contains("link1") && model.warnings[0].contains("stands in"));
    // Its visual mesh (the same file) is not found either: a warning, not a silent loss.
    assert!(
        model.warnings[1].contains("link 'link1': visual mesh package://pkg_a/meshes/box.stl")
            && model.warnings[1].contains("left out of the recording"),
        "{}",
        model.warnings[1]
    );
    let Geometry::Capsule { radius, length } = model.collisions[0].geometry else {
        panic!("a capsule stands in: {:?}", model.collisions[0].geometry);
    };
    // The solid ellipsoid of I = diag(0.01, 0.01, 0.002), m = 1 (I_x = m (b² + c²) / 5):
    // semi-axes √0.005, √0.005 and √0.045 (along z): radius √0.005, cylinder
    // 2 (√0.045 − √0.005), centred on the centre of mass.
    let (r, c) = (0.005f64.sqrt(), 0.045f64.sqrt());
    assert!(
        (radius - r).abs() < 1e-9 && (length - 2.0 * (c - r)).abs() < 1e-9,
        "{radius} {length}"
    );
    let c = model.collisions[0].placement.translation.vector;
    assert!((c - Vector3::new(0.0, 0.0, 0.1)).norm() < 1e-12, "{c}");
}

/// The engine's collider of each mesh, per `mesh_collision`: every vertex of the mesh lies
/// in (or on) its convex hull and its decomposition; the trimesh passes through them.
#[test]
fn mesh_colliders_contain_every_vertex() {
    let dir = common::repo("robots/panda");
    let urdf = dir.join("example-robot-data/robots/panda_description/urdf/panda.urdf");
    let paths = MeshPaths::new(urdf.parent().unwrap()).package_dir(&dir);
    let panda = RobotModel::from_urdf_file_with_meshes(&urdf, "panda_hand_tcp", &paths).unwrap();
    let arm = mesh_arm(MissingMeshes::Error).unwrap();
    for model in [&panda, &arm] {
        for kind in [
            MeshCollision::ConvexHull,
            MeshCollision::Decomposition,
            MeshCollision::Trimesh,
        ] {
            let cfg = EngineConfig {
                mesh_collision: kind,
                ..EngineConfig::default()
            };
            let sim = SimWorld::new(model, &cfg).unwrap();
            assert!(sim.warnings().is_empty(), "{:?}", sim.warnings());
            // One collider per collision shape, in order (none is skipped here).
            assert_eq!(sim.robot_colliders().len(), model.collisions.len());
            let mut worst: f64 = 0.0;
            for (&(h, _), shape) in sim.robot_colliders().iter().zip(&model.collisions) {
                let Geometry::Mesh {
                    data: Some(mesh), ..
                } = &shape.geometry
                else {
                    continue;
                };
                let c = &sim.physics().colliders[h];
                let local = c.position_wrt_parent().expect("on its link");
                for v in &mesh.vertices {
                    let p_body = shape.placement * Point3::from(v.coords);
                    let p = local.inverse_transform_point(rapier3d_f64::math::Vector::new(
                        p_body.x, p_body.y, p_body.z,
                    ));
                    worst = worst.max(c.shape().distance_to_local_point(p, true));
                }
            }
            eprintln!(
                "{} {kind:?}: worst vertex distance outside {worst:.1e} m",
                model.name
            );
            assert!(worst < 1e-9, "{} {kind:?}: {worst:e}", model.name);
        }
    }
}

/// With `contact.model = "engine"` every moving link needs a collider: the mesh arm's link3
/// has none, which is an error naming it, unless the scene lists it in `no_collider`.
#[test]
fn a_link_without_collider_fails_an_engine_contact_scene() {
    let path = fixtures().join("mesh_arm.toml");
    let scene = Scene::load(&path, &[]).unwrap();
    let e = nullspace::scene::scene_engine(&scene)
        .err()
        .expect("link3 has no collider");
    assert!(
        e.to_string().contains("link3") && e.to_string().contains("no_collider"),
        "{e}"
    );
    let meant = Scene::load(&path, &[r#"robot.no_collider=["link3"]"#.into()]).unwrap();
    let sim = nullspace::scene::scene_engine(&meant).unwrap();
    assert_eq!(sim.bodies_without_collider(), ["link3"]);
    // A missing mesh in a scene: the error names the scene, the link and the URI.
    let bare = Scene::load(&path, &[r#"robot.package_dirs=[]"#.into()]);
    let Err(e) = bare else {
        panic!("pkg_a is not found without package_dirs");
    };
    let m = e.to_string();
    assert!(
        m.contains("mesh_arm.toml") && m.contains("link1") && m.contains("package://pkg_a"),
        "{m}"
    );
}

/// `--set`s that run the mesh arm with its package not found and `missing_meshes = "warn"`:
/// link1's collision mesh stands in as a capsule, its visual mesh is left out, link3 has no
/// collider on purpose.
const MISSING_MESHES_WARN: [&str; 6] = [
    "--set",
    r#"robot.no_collider=["link3"]"#,
    "--set",
    r#"robot.package_dirs=[]"#,
    "--set",
    r#"robot.missing_meshes="warn""#,
];

/// The warning of link1's missing visual mesh (after its `model: ` origin).
const VISUAL_WARNING: &str = "model: link 'link1': visual mesh package://pkg_a/meshes/box.stl";

/// Warnings reach the user: `scene run` prints the model's and the engine's warnings (a
/// missing collision mesh and a missing visual mesh) and logs them as warning events.
#[test]
fn scene_run_prints_the_warnings() {
    let dir = std::env::temp_dir().join(format!("nullspace_mesh_warn_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let rrd = dir.join("mesh_arm.rrd");
    let mut args = vec![
        "run",
        "tests/fixtures/meshes/mesh_arm.toml",
        "--save",
        rrd.to_str().unwrap(),
    ];
    args.extend(MISSING_MESHES_WARN);
    let out = common::scene(&args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("warning:")
            && err.contains("model: link 'link1'")
            && err.contains("stands in"),
        "{err}"
    );
    let visual = VISUAL_WARNING;
    assert!(
        err.contains(visual) && err.contains("left out of the recording"),
        "{err}"
    );
    assert_eq!(err.matches(visual).count(), 1, "printed once: {err}");
    let events: Vec<String> = common::rrd::chunks(&rrd)
        .iter()
        .filter(|(bp, c)| !bp && c.entity_path().to_string() == "/events")
        .flat_map(|(_, c)| common::rrd::chunk_strings(c, "TextLog:text"))
        .collect();
    assert!(
        events.iter().any(|e| e.contains(visual)),
        "a warning event: {events:?}"
    );
    std::fs::remove_dir_all(&dir).ok();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("joint damping / friction")
            && text.contains("1–3: damping 0.2, friction 0.1"),
        "{text}"
    );
}

/// `scene sweep` prints the runs' warnings through the same path (their warning events):
/// each distinct one once (here both runs have it), with how many runs had it when not all
/// did.
#[test]
fn scene_sweep_prints_the_warnings_once() {
    let out_dir = common::scratch("mesh_sweep_warnings");
    let mut args = vec![
        "sweep",
        "tests/fixtures/meshes/mesh_arm.toml",
        "--vary",
        "duration=0.02,0.03",
        "--out",
        out_dir.to_str().unwrap(),
    ];
    args.extend(MISSING_MESHES_WARN);
    let out = common::scene(&args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let visual = VISUAL_WARNING;
    let lines: Vec<&str> = err.lines().filter(|l| l.contains(visual)).collect();
    assert_eq!(lines.len(), 1, "{err}");
    assert!(
        lines[0].starts_with("warning: ") && lines[0].contains("left out of the recording"),
        "{err}"
    );
}

/// A model loaded without its meshes: the engine skips them with a warning per mesh, and the
/// link is left without a collider.
#[test]
fn unloaded_meshes_are_engine_warnings() {
    let model = RobotModel::from_urdf_file(fixtures().join("mesh_arm.urdf"), "tool").unwrap();
    let sim = SimWorld::new(&model, &EngineConfig::default()).unwrap();
    assert_eq!(sim.warnings().len(), 2, "{:?}", sim.warnings());
    assert!(sim.warnings()[0].contains("link1"));
    assert_eq!(sim.bodies_without_collider(), ["link1", "link2", "link3"]);
}
