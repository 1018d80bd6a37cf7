//! Rerun recordings of a run and of a comparison, read back with Rerun's own decoder in Rust
//! (`tests/common/rrd.rs`), and cross-checked with Rerun's Python reader (`tests/read_rrd.py`)
//! where `rerun-sdk` is installed (`.ci/run` installs it; elsewhere the check prints a notice).

mod common;

use std::path::{Path, PathBuf};

use nalgebra::{DVector, Isometry3, Translation3, UnitQuaternion, Vector3};
use nullspace::dynamics::{forward_kinematics, Data};
use nullspace::model::RobotModel;
use nullspace::record::rerun::{group_of, series_path, RobotFrames};
use nullspace::record::{
    Event, EventKind, Obstacle, RecordTarget, Recorder, RunSpec, SeriesLayout, Snapshot,
    StepRecord, TaskStatus, Trace,
};
use nullspace::sim::ObstaclePart;
use rerun::external::re_importer::{urdf_joint_transform, UrdfTree};
use serde_json::Value;

const TASKS: usize = 2;

/// What a synthetic run produced, to compare with the recording.
struct Run {
    steps: usize,
    /// Control steps per snapshot.
    every: usize,
    snapshots: usize,
    contact_snapshots: usize,
    events: usize,
    series: SeriesLayout,
}

fn scene_text() -> &'static str {
    "name = \"synthetic\"\n[controller]\nkind = \"dynamic\"\n"
}

/// A mesh part's shape: the convex hull of a box mesh (what a scene's `shape = "mesh"` is).
fn cup_hull() -> nullspace::sim::ObstacleShape {
    let stl = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/meshes/box_binary.stl"
    );
    let mesh = nullspace::model::MeshData::load(stl, &nalgebra::Vector3::repeat(0.5)).unwrap();
    let (v, t) =
        nullspace::sim::collider_triangles(&mesh, nullspace::sim::MeshCollision::ConvexHull)
            .unwrap();
    nullspace::sim::ObstacleShape::Hull {
        vertices: v.into(),
        triangles: t.into(),
    }
}

fn obstacles() -> Vec<Obstacle> {
    vec![
        Obstacle {
            name: "human".into(),
            parts: vec![ObstaclePart::capsule("arm", 0.1, 0.3)],
            color: [200, 160, 140, 255],
        },
        Obstacle {
            name: "table".into(),
            parts: vec![
                ObstaclePart::cuboid("top", 0.4, 0.3, 0.02),
                ObstaclePart::sphere("knob", 0.05).at(Isometry3::translation(0.3, 0.2, 0.05)),
                ObstaclePart::new("cup", cup_hull()).at(Isometry3::translation(-0.2, 0.1, 0.05)),
            ],
            color: [120, 90, 60, 255],
        },
    ]
}

/// A run of `steps` control steps at 1 kHz with a 3-D snapshot every `every` steps: a smooth
/// joint motion, a contact between 0.5 s and 1.0 s, and a few events.
fn synthetic_run(
    rec: &Recorder,
    prefix: &str,
    model: &RobotModel,
    steps: usize,
    every: usize,
    series: SeriesLayout,
) -> Run {
    let n = model.nv();
    let obstacles = obstacles();
    let mut rr = rec
        .run(&RunSpec {
            prefix,
            model,
            urdf: &common::repo("robots/lwr4.urdf"),
            scene_text: scene_text(),
            obstacles: &obstacles,
            tasks: TASKS,
            measured: false,
            extra_columns: &[],
            limits: false,
            snapshots: steps / every + 1,
            series,
            mesh_collision: Default::default(),
        })
        .expect("run recording starts");
    let mut trace = Trace::new(n, TASKS, steps);
    let mut data = Data::new(model);
    let (mut q, mut qd, tau, tau_ext, tau_msr) = (
        DVector::zeros(n),
        DVector::zeros(n),
        DVector::from_element(n, 1.0),
        DVector::zeros(n),
        DVector::zeros(n),
    );
    let mut snapshot = Snapshot::default();
    let (mut snapshots, mut contact_snapshots, mut events) = (0, 0, 0);
    let mut was_active = false;
    for k in 0..steps {
        let t = k as f64 * 1e-3;
        for i in 0..n {
            q[i] = 0.5 * (t + i as f64).sin();
            qd[i] = 0.5 * (t + i as f64).cos();
        }
        forward_kinematics(model, &mut data, &q);
        let ee = data.frame_pose(model.tip).translation.vector;
        let active = (0.5..1.0).contains(&t);
        let force = if active {
            Vector3::new(0.0, 10.0, 0.0)
        } else {
            Vector3::zeros()
        };
        let tasks = [
            TaskStatus {
                err: 0.01 * t,
                sigma: 0.2,
                lambda: 0.0,
            },
            TaskStatus {
                err: 0.1,
                sigma: 0.05 + t,
                lambda: 0.01,
            },
        ];
        trace.push(&StepRecord {
            t,
            q: &q,
            qd: &qd,
            tau: &tau,
            tau_ext: &tau_ext,
            tau_msr: &tau_msr,
            ee,
            ee_d: ee + Vector3::new(0.0, 0.0, 0.01),
            ori_eta: 1.0,
            ori_eps: Vector3::zeros(),
            tasks: &tasks,
            contact_force: force,
            contact_active: active,
            measured: None,
            extra: &[],
            limits: None,
        });
        if active != was_active {
            let (kind, text) = if active {
                (EventKind::ContactStart, "contact starts")
            } else {
                (EventKind::ContactEnd, "contact ends")
            };
            rr.event(&Event {
                t,
                kind,
                text: text.into(),
            })
            .expect("event");
            events += 1;
            was_active = active;
        }
        if k == 100 {
            let e = Event {
                t,
                kind: EventKind::Saturation(vec![2, 4]),
                text: "torque saturated at joints 2, 4".into(),
            };
            rr.event(&e).expect("event");
            events += 1;
        }
        if k % every == 0 {
            snapshot.t = t;
            snapshot.bodies.clear();
            snapshot.bodies.extend((0..=n).map(|i| data.body_pose(i)));
            snapshot.obstacles.clear();
            snapshot
                .obstacles
                .push(Isometry3::translation(0.6, 0.0, 0.3 + 0.1 * t));
            snapshot
                .obstacles
                .push(Isometry3::translation(0.5, 0.0, 0.0));
            snapshot.contacts.clear();
            if active {
                snapshot.contacts.push((ee, force));
                contact_snapshots += 1;
            }
            rr.snapshot(&snapshot, &trace).expect("snapshot");
            snapshots += 1;
        }
    }
    rr.finish(&trace).expect("finish");
    Run {
        steps,
        every,
        snapshots,
        contact_snapshots,
        events,
        series,
    }
}

fn out_dir() -> PathBuf {
    common::scratch("recording")
}

fn read_back(file: &Path) -> Value {
    common::read_rrd(file)
}

fn entity<'a>(summary: &'a Value, path: &str) -> &'a Value {
    let e = &summary["entities"][format!("/{path}")];
    assert!(!e.is_null(), "entity /{path} missing from the recording");
    e
}

fn rows(summary: &Value, path: &str) -> u64 {
    entity(summary, path)["rows"].as_u64().unwrap_or(0)
}

fn static_rows(summary: &Value, path: &str) -> u64 {
    entity(summary, path)["static_rows"].as_u64().unwrap_or(0)
}

fn has_component(summary: &Value, path: &str, needle: &str) -> bool {
    entity(summary, path)["components"]
        .as_array()
        .is_some_and(|c| {
            c.iter()
                .any(|s| s.as_str().is_some_and(|s| s.contains(needle)))
        })
}

/// A time-series or snapshot entity: at least one row, at most `max`, the last at `t_last`.
fn assert_rows(s: &Value, e: &str, max: u64, t_last: f64) {
    let n = rows(s, e);
    assert!(n > 0 && n <= max, "{e}: {n} rows, at most {max}");
    let t_max = entity(s, e)["t_max"].as_f64().unwrap_or(-1.0);
    assert!(
        (t_max - t_last).abs() < 1e-9,
        "{e} ends at {t_max} s, not {t_last} s"
    );
}

/// Every entity a run under `prefix` must hold, with its row count.
fn check_run(s: &Value, prefix: &str, model: &RobotModel, run: &Run) {
    let p = |rel: &str| {
        if prefix.is_empty() {
            rel.to_string()
        } else {
            format!("{prefix}/{rel}")
        }
    };
    let steps = run.steps as u64;
    let snaps = run.snapshots as u64;
    // Every entity ends with the run's last step (snapshot); runs of equal rows inside are
    // left out (`record::rerun` constant runs), so at most one row per step (snapshot).
    let t_last = (run.steps - 1) as f64 * 1e-3;
    let t_snap = ((run.steps - 1) / run.every * run.every) as f64 * 1e-3;
    // Time series: every control step, on every series of the trace.
    let first = match run.series {
        SeriesLayout::PerColumn => {
            for group in ["q", "qd", "tau", "tau_ext", "tau_msr"] {
                for i in 1..=model.nv() {
                    let e = p(&format!("plots/{group}/{i}"));
                    assert_rows(s, &e, steps, t_last);
                    assert!(has_component(s, &e, "Scalars:scalars"), "{e} holds Scalars");
                }
            }
            for what in ["task_err", "sigma", "lambda"] {
                for k in 1..=TASKS {
                    assert_rows(s, &p(&format!("plots/{what}/{k}")), steps, t_last);
                }
            }
            for axis in ["x", "y", "z"] {
                assert_rows(s, &p(&format!("plots/contact_force/{axis}")), steps, t_last);
                assert_rows(s, &p(&format!("plots/ee/{axis}")), steps, t_last);
                assert_rows(s, &p(&format!("plots/ee/{axis}d")), steps, t_last);
            }
            p("plots/q/1")
        }
        SeriesLayout::PerGroup => {
            for group in [
                "q",
                "qd",
                "tau",
                "tau_ext",
                "tau_msr",
                "task_err",
                "sigma",
                "lambda",
                "contact_force",
                "ee",
            ] {
                let e = p(&format!("plots/{group}"));
                assert_rows(s, &e, steps, t_last);
                assert!(
                    has_component(s, &e, "SeriesLines:names"),
                    "{e} names its series"
                );
            }
            let stray = s["entities"].as_object().map_or(0, |m| {
                m.keys()
                    .filter(|k| k.starts_with(&format!("/{}", p("plots/q/"))))
                    .count()
            });
            assert_eq!(stray, 0, "no per-column entities in the wide layout");
            let ori = s["entities"].get(format!("/{}", p("plots/ori_err")));
            assert!(ori.is_none(), "the orientation error is in plots/ee");
            p("plots/q")
        }
    };
    assert_rows(s, &p("plots/contact_active"), steps, t_last);
    let t_max = entity(s, &first)["t_max"].as_f64().unwrap_or(-1.0);
    let expected = (run.steps - 1) as f64 * 1e-3;
    assert!(
        (t_max - expected).abs() < 1e-9,
        "last sim_time {t_max} s, expected {expected} s"
    );

    // 3-D: one transform per snapshot for the base and each of the 7 joints.
    for j in ["base", "joint_1", "joint_4", "joint_7"] {
        let e = p(&format!("world/robot/joints/{j}"));
        // The translation's, the rotation's and the named frames' rows, each in chunks of
        // its own: each at most one row per snapshot.
        assert_rows(s, &e, 3 * snaps, t_snap);
        assert!(
            has_component(s, &e, "Transform3D:child_frame"),
            "{e} names its frames"
        );
    }
    // Link geometry from the URDF importer: 9 visuals (link_0..link_7, tool), static.
    let visuals = s["entities"]
        .as_object()
        .map(|m| {
            m.keys()
                .filter(|k| {
                    k.starts_with(&format!("/{}", p("world/robot/")))
                        && k.contains("/visual_geometries/")
                })
                .filter(|k| m[*k]["static_rows"].as_u64().unwrap_or(0) > 0)
                .filter(|k| {
                    m[*k]["components"].as_array().is_some_and(|c| {
                        c.iter().any(|x| {
                            x.as_str().is_some_and(|x| {
                                x.contains("Capsules3D")
                                    || x.contains("Cylinders3D")
                                    || x.contains("Ellipsoids3D")
                            })
                        })
                    })
                })
                .count()
        })
        .unwrap_or(0);
    assert_eq!(visuals, 9, "visual geometries of the LWR");
    for (o, parts) in [
        ("human", &[("arm", "Capsules3D")][..]),
        (
            "table",
            &[
                ("top", "Boxes3D"),
                ("knob", "Ellipsoids3D"),
                ("cup", "Mesh3D"),
            ][..],
        ),
    ] {
        let e = p(&format!("world/obstacles/{o}"));
        // The translation's and the rotation's rows: each at most one per snapshot.
        assert_rows(s, &e, 2 * snaps, t_snap);
        for (part, archetype) in parts {
            let e = p(&format!("world/obstacles/{o}/{part}"));
            assert!(static_rows(s, &e) > 0, "{e} geometry");
            assert!(has_component(s, &e, archetype), "{e} is a {archetype}");
            assert!(has_component(s, &e, "Transform3D"), "{e} placement");
        }
    }
    assert_eq!(rows(s, &p("world/contacts")), snaps);
    assert_eq!(rows(s, &p("world/contacts/force")), snaps);
    assert!(has_component(
        s,
        &p("world/contacts/force"),
        "Arrows3D:vectors"
    ));
    assert_rows(s, &p("world/tool/actual"), snaps, t_snap);
    assert_rows(s, &p("world/tool/desired"), snaps, t_snap);
    assert!(static_rows(s, &p("world/tool_path/actual")) > 0);
    assert!(static_rows(s, &p("world/tool_path/desired")) > 0);
    assert_eq!(rows(s, &p("events")), run.events as u64);
    assert!(has_component(s, &p("events"), "TextLog:text"));
    assert!(static_rows(s, &p("scene")) > 0 && has_component(s, &p("scene"), "TextDocument:text"));
    assert!(run.contact_snapshots > 0);
}

#[test]
fn run_recording_reads_back_with_expected_entities_and_rows() {
    let model = common::lwr();
    let file = out_dir().join("run.rrd");
    let _ = std::fs::remove_file(&file);
    let rec = Recorder::new(RecordTarget::File(file.clone()), "nullspace_test").expect("recorder");
    assert_eq!(
        rec.open_command(),
        Some(format!("rerun {}", file.display()))
    );
    let run = synthetic_run(&rec, "", &model, 1500, 10, SeriesLayout::default());
    rec.flush().expect("flush");
    drop(rec);
    let s = read_back(&file);
    assert_eq!(s["recordings"].as_u64(), Some(1));
    assert!(s["timelines"]
        .as_array()
        .is_some_and(|t| t.iter().any(|x| x == "sim_time")));
    assert_eq!(run.snapshots, 150);
    check_run(&s, "", &model, &run);
}

#[test]
fn compare_recording_holds_each_run_under_its_prefix() {
    let model = common::lwr();
    let file = out_dir().join("compare.rrd");
    let _ = std::fs::remove_file(&file);
    let rec = Recorder::new(RecordTarget::File(file.clone()), "nullspace_test").expect("recorder");
    let a = synthetic_run(&rec, "ideal", &model, 1200, 10, SeriesLayout::default());
    let b = synthetic_run(&rec, "engine", &model, 1100, 20, SeriesLayout::default());
    rec.flush().expect("flush");
    drop(rec);
    let s = read_back(&file);
    assert_eq!(
        s["recordings"].as_u64(),
        Some(1),
        "one recording for both runs"
    );
    check_run(&s, "ideal", &model, &a);
    check_run(&s, "engine", &model, &b);
    // Nothing outside the two prefixes but the URDF importer's per-run static transforms.
    let stray: Vec<&String> = s["entities"]
        .as_object()
        .map(|m| {
            m.keys()
                .filter(|k| !k.starts_with("/ideal/") && !k.starts_with("/engine/"))
                .filter(|k| !k.starts_with("/__"))
                .collect()
        })
        .unwrap_or_default();
    assert!(
        stray.is_empty(),
        "entities outside the run prefixes: {stray:?}"
    );
}

#[test]
fn per_column_series_layout_holds_one_entity_per_trace_column() {
    let model = common::lwr();
    let file = out_dir().join("per_column.rrd");
    let _ = std::fs::remove_file(&file);
    let rec = Recorder::new(RecordTarget::File(file.clone()), "nullspace_test").expect("recorder");
    let run = synthetic_run(&rec, "narrow", &model, 700, 10, SeriesLayout::PerColumn);
    rec.flush().expect("flush");
    drop(rec);
    check_run(&read_back(&file), "narrow", &model, &run);
}

#[test]
fn two_runs_under_one_prefix_are_refused() {
    let model = common::lwr();
    let file = out_dir().join("duplicate.rrd");
    let rec = Recorder::new(RecordTarget::File(file), "nullspace_test").expect("recorder");
    let spec = RunSpec {
        prefix: "a",
        model: &model,
        urdf: &common::repo("robots/lwr4.urdf"),
        scene_text: "",
        obstacles: &[],
        tasks: 1,
        measured: false,
        extra_columns: &[],
        limits: false,
        snapshots: 0,
        series: SeriesLayout::PerColumn,
        mesh_collision: Default::default(),
    };
    assert!(rec.run(&spec).is_ok());
    assert!(matches!(
        rec.run(&spec),
        Err(nullspace::record::RecordError::DuplicatePrefix(_))
    ));
}

#[test]
fn disabled_recorder_records_nothing_and_accepts_everything() {
    let model = common::lwr();
    let rec = Recorder::new(RecordTarget::None, "nullspace_test").expect("recorder");
    assert_eq!(rec.open_command(), None);
    let run = synthetic_run(&rec, "", &model, 50, 10, SeriesLayout::PerColumn);
    assert_eq!(run.snapshots, 5);
    rec.flush().expect("flush");
}

/// The joint transforms computed from our body placements equal the URDF importer's own
/// `compute_joint_transform` at the same joint values. Tolerance 2e-6 (m and quaternion
/// components): both are rounded to f32 (ε ≈ 6e-8 relative) after a few products of
/// rotations near unit size.
#[test]
fn joint_transforms_from_body_placements_match_the_urdf_importer() {
    let model = common::lwr();
    let urdf = common::repo("robots/lwr4.urdf");
    let frames = RobotFrames::new(&model, &urdf, "").expect("frames");
    let tree = UrdfTree::from_file_path(&urdf, None).expect("importer reads the URDF");
    let mut rng = common::Rng(7);
    let mut data = Data::new(&model);
    let base = Isometry3::from_parts(
        Translation3::new(0.1, -0.2, 0.3),
        UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3),
    );
    let names: Vec<String> = frames.joint_names().map(String::from).collect();
    assert_eq!(
        names.len(),
        model.nv() + 1,
        "base + one transform per joint"
    );
    let mut worst: f64 = 0.0;
    for _ in 0..20 {
        let q = rng.config(&model);
        forward_kinematics(&model, &mut data, &q);
        let bodies: Vec<_> = (0..=model.nv()).map(|i| base * data.body_pose(i)).collect();
        let mut out = Vec::new();
        frames
            .joint_transforms(&bodies, &mut out)
            .expect("transforms");
        for (name, pose) in names.iter().zip(&out) {
            let (t, r) = (pose.translation, pose.quaternion);
            let (et, er) = if name == "base" {
                let q = base.rotation.quaternion();
                (
                    [base.translation.x, base.translation.y, base.translation.z],
                    [q.i, q.j, q.k, q.w],
                )
            } else {
                let i = model.joint_id(name).expect("joint in model");
                let j = tree.get_joint_by_name(name).expect("joint in URDF");
                let r = urdf_joint_transform::internal::compute_joint_transform(j, q[i], false)
                    .expect("revolute");
                (
                    [
                        r.translation.x as f64,
                        r.translation.y as f64,
                        r.translation.z as f64,
                    ],
                    [
                        r.quaternion.x as f64,
                        r.quaternion.y as f64,
                        r.quaternion.z as f64,
                        r.quaternion.w as f64,
                    ],
                )
            };
            // q and −q are the same rotation.
            let dot: f64 = (0..4).map(|k| r[k] as f64 * er[k]).sum();
            let sign = if dot < 0.0 { -1.0 } else { 1.0 };
            for k in 0..3 {
                worst = worst.max((t[k] as f64 - et[k]).abs());
            }
            for k in 0..4 {
                worst = worst.max((sign * r[k] as f64 - er[k]).abs());
            }
        }
    }
    println!("largest difference from the importer: {worst:e}");
    assert!(worst < 2e-6, "largest difference {worst}");
}

/// The pose the viewer draws (its own transform resolution, `re_tf`) of every URDF link
/// and every obstacle, at each snapshot and between snapshots, against the run's.
#[test]
fn the_viewer_draws_each_link_and_obstacle_where_the_run_had_it() {
    let model = common::lwr();
    let file = out_dir().join("viewer_poses.rrd");
    let _ = std::fs::remove_file(&file);
    let rec = Recorder::new(RecordTarget::File(file.clone()), "nullspace_test").expect("recorder");
    synthetic_run(&rec, "", &model, 1500, 10, SeriesLayout::default());
    rec.flush().expect("flush");
    drop(rec);
    check_viewer_poses(&file, "", &model, 1500, 10);
}

/// The same for two runs under their prefixes in one recording (`scene compare`).
#[test]
fn the_viewer_draws_each_run_of_a_comparison_where_it_was() {
    let model = common::lwr();
    let file = out_dir().join("viewer_compare.rrd");
    let _ = std::fs::remove_file(&file);
    let rec = Recorder::new(RecordTarget::File(file.clone()), "nullspace_test").expect("recorder");
    synthetic_run(&rec, "ideal", &model, 600, 10, SeriesLayout::default());
    synthetic_run(&rec, "engine", &model, 500, 20, SeriesLayout::default());
    rec.flush().expect("flush");
    drop(rec);
    check_viewer_poses(&file, "ideal", &model, 600, 10);
    check_viewer_poses(&file, "engine", &model, 500, 20);
}

/// Checks the viewer's poses of the links and obstacles of [`synthetic_run`] under `prefix`.
fn check_viewer_poses(file: &Path, prefix: &str, model: &RobotModel, steps: usize, every: usize) {
    let viewer = common::viewer::ViewerPoses::open(file);
    let frames =
        RobotFrames::new(model, &common::repo("robots/lwr4.urdf"), prefix).expect("frames");
    let links: Vec<&nullspace::model::Frame> = model
        .frames
        .iter()
        .filter(|f| f.name.starts_with("link_"))
        .collect();
    assert_eq!(links.len(), model.nv() + 1, "link_0 … link_7");
    let p = |rel: &str| {
        if prefix.is_empty() {
            rel.to_string()
        } else {
            format!("{prefix}/{rel}")
        }
    };
    let mut data = Data::new(model);
    let mut worst: f64 = 0.0;
    let mut check =
        |what: &str, got: Option<common::viewer::Pose>, want: &Isometry3<f64>, t: f64| {
            let got = got.unwrap_or_else(|| panic!("the viewer has no pose of {what} at {t} s"));
            let dt = (got.translation - want.translation.vector).amax();
            let dr = (got.matrix - want.rotation.to_rotation_matrix().matrix()).amax();
            assert!(
                dt < 2e-5 && dr < 2e-5,
                "{what} at {t} s: the viewer draws it {dt:e} m, {dr:e} off the run's pose"
            );
            worst = worst.max(dt).max(dr);
        };
    for k in (0..steps).step_by(every) {
        let ts = k as f64 * 1e-3;
        let q = DVector::from_fn(model.nv(), |i, _| 0.5 * (ts + i as f64).sin());
        forward_kinematics(model, &mut data, &q);
        // At the snapshot and half-way to the next one (the viewer holds the last pose).
        for t in [ts, ts + 0.5e-3 * every as f64] {
            // A comparison's second run stands beside the first: its `P/world` is offset.
            let world = viewer
                .entity(&p("world"), t)
                .map_or(Isometry3::identity(), |w| w.isometry());
            for f in &links {
                let want = world * data.body_pose(f.body) * f.placement;
                check(
                    &f.name,
                    viewer.frame(&frames.frame_of(&f.name), t),
                    &want,
                    t,
                );
            }
            let human = world * Isometry3::translation(0.6, 0.0, 0.3 + 0.1 * ts);
            check(
                "human",
                viewer.entity(&p("world/obstacles/human"), t),
                &human,
                t,
            );
            let table = world * Isometry3::translation(0.5, 0.0, 0.0);
            check(
                "table",
                viewer.entity(&p("world/obstacles/table"), t),
                &table,
                t,
            );
        }
    }
    println!("{prefix}: largest difference from the run's poses: {worst:e}");
}

#[test]
fn series_paths_follow_the_design() {
    let cases = [
        ("t", None),
        ("q3", Some("plots/q/3")),
        ("qd7", Some("plots/qd/7")),
        ("tau1", Some("plots/tau/1")),
        ("tau_ext4", Some("plots/tau_ext/4")),
        ("tau_msr2", Some("plots/tau_msr/2")),
        ("ee_y", Some("plots/ee/y")),
        ("ee_zd", Some("plots/ee/zd")),
        ("ori_eta", Some("plots/ori_err/eta")),
        ("ori_eps2", Some("plots/ori_err/eps2")),
        ("task2_err", Some("plots/task_err/2")),
        ("task1_sigma", Some("plots/sigma/1")),
        ("task3_lambda", Some("plots/lambda/3")),
        ("contact_fz", Some("plots/contact_force/z")),
        ("contact_active", Some("plots/contact_active")),
    ];
    for (col, want) in cases {
        assert_eq!(series_path(col).as_deref(), want, "{col}");
    }
    // The entity of each column in the default layout: its group.
    for (col, group) in [
        ("q3", "plots/q"),
        ("tau_msr2", "plots/tau_msr"),
        ("ee_zd", "plots/ee"),
        ("ori_eps2", "plots/ee"),
        ("task3_lambda", "plots/lambda"),
        ("contact_fz", "plots/contact_force"),
        ("contact_active", "plots/contact_active"),
        ("dist_forearm", "plots/distance"),
        ("act_link_4_forearm", "plots/activation"),
    ] {
        let path = series_path(col).expect("a series");
        assert_eq!(group_of(&path), group, "{col}");
    }
    // Every column of a trace maps to a distinct path.
    let trace = Trace::new(7, 3, 0);
    let mut paths: Vec<String> = trace
        .columns()
        .iter()
        .filter_map(|c| series_path(c))
        .collect();
    let len = paths.len();
    paths.sort();
    paths.dedup();
    assert_eq!(paths.len(), len);
    assert_eq!(len, trace.width() - 1);
}

/// The cost of recording a 25-s run at 1 kHz (7 joints, 2 tasks, 3-D at 100 Hz): the same
/// synthetic run without a recording, written to a file, and (if `RECORDING_COST_CONNECT`
/// names a running viewer, e.g. `127.0.0.1:9877`) streamed live. Prints seconds; asserts
/// nothing about time. Run with
/// `cargo test --release --test recording recording_cost -- --ignored --nocapture`.
#[test]
#[ignore]
fn recording_cost_of_a_25_s_run() {
    let model = common::lwr();
    // The machine is shared: the best of 3 runs.
    let time = |target: RecordTarget, series: SeriesLayout| {
        let mut best = (f64::INFINITY, f64::INFINITY);
        for _ in 0..3 {
            let start = std::time::Instant::now();
            let rec = Recorder::new(target.clone(), "nullspace_cost").expect("recorder");
            let run = synthetic_run(&rec, "", &model, 25_000, 10, series);
            let logged = start.elapsed().as_secs_f64();
            rec.flush().expect("flush");
            drop(rec);
            assert_eq!(run.snapshots, 2500);
            let total = start.elapsed().as_secs_f64();
            if total < best.1 {
                best = (logged, total);
            }
        }
        best
    };
    let (base, _) = time(RecordTarget::None, SeriesLayout::PerColumn);
    println!("no recording: {base:.3} s (synthetic run: FK + trace per step)");
    for series in [SeriesLayout::PerColumn, SeriesLayout::PerGroup] {
        let file = out_dir().join(format!("cost_{series:?}.rrd"));
        let (logged, total) = time(RecordTarget::File(file.clone()), series);
        let size = std::fs::metadata(&file).map(|m| m.len()).unwrap_or(0);
        println!(
            "file, {series:?}: {total:.3} s ({:.3} s more; until finish {logged:.3} s, flush {:.3} s), {:.1} MB",
            total - base,
            total - logged,
            size as f64 / 1e6
        );
        if let Ok(addr) = std::env::var("RECORDING_COST_CONNECT") {
            let (logged, total) = time(RecordTarget::Connect(addr), series);
            println!(
                "live, {series:?}: {total:.3} s ({:.3} s more; until finish {logged:.3} s)",
                total - base
            );
        }
    }
}

#[test]
fn a_trace_of_another_layout_is_an_error_not_a_panic() {
    let model = common::lwr();
    let rec = Recorder::new(
        RecordTarget::File(out_dir().join("mismatch.rrd")),
        "nullspace_test",
    )
    .expect("recorder");
    let mut rr = rec
        .run(&RunSpec {
            prefix: "",
            model: &model,
            urdf: &common::repo("robots/lwr4.urdf"),
            scene_text: "",
            obstacles: &[],
            tasks: 2,
            measured: false,
            extra_columns: &[],
            limits: false,
            snapshots: 1,
            series: SeriesLayout::default(),
            mesh_collision: Default::default(),
        })
        .expect("run");
    let snap = Snapshot {
        t: 0.0,
        bodies: vec![Isometry3::identity(); model.nv() + 1],
        ..Snapshot::default()
    };
    let three_tasks = Trace::new(model.nv(), 3, 1);
    assert!(rr.snapshot(&snap, &three_tasks).is_err());
    let few_bodies = Snapshot {
        bodies: vec![Isometry3::identity(); 3],
        ..snap.clone()
    };
    assert!(rr
        .snapshot(&few_bodies, &Trace::new(model.nv(), 2, 1))
        .is_err());
    let one_obstacle = Snapshot {
        obstacles: vec![Isometry3::identity()],
        ..snap.clone()
    };
    assert!(rr
        .snapshot(&one_obstacle, &Trace::new(model.nv(), 2, 1))
        .is_err());
    assert!(rr.snapshot(&snap, &Trace::new(model.nv(), 2, 1)).is_ok());
    assert!(rr.finish(&three_tasks).is_err());
}

/// The path a live recording takes (buffers sent every period while the run goes), written to
/// a file with a zero period so that every snapshot triggers a send: the recording holds the
/// same rows as one sent at the end, none lost and none doubled.
#[test]
fn sending_while_the_run_goes_loses_and_doubles_nothing() {
    let model = common::lwr();
    let file = out_dir().join("periodic.rrd");
    let _ = std::fs::remove_file(&file);
    let rec = Recorder::new(RecordTarget::File(file.clone()), "nullspace_test")
        .expect("recorder")
        .with_send_period(Some(std::time::Duration::ZERO));
    let a = synthetic_run(&rec, "a", &model, 900, 10, SeriesLayout::PerGroup);
    let b = synthetic_run(&rec, "b", &model, 700, 7, SeriesLayout::PerColumn);
    rec.flush().expect("flush");
    drop(rec);
    let s = read_back(&file);
    check_run(&s, "a", &model, &a);
    check_run(&s, "b", &model, &b);
}

/// The values the recording holds are the values the run logged: the wide `q` series at
/// every step (`q_i = 0.5 sin(t + i)`, rounded to the nearest `f32` and nothing else), in
/// time order, none lost or doubled; both layouts.
#[test]
fn recorded_series_hold_the_logged_values() {
    let model = common::lwr();
    let file = out_dir().join("values.rrd");
    let _ = std::fs::remove_file(&file);
    let rec = Recorder::new(RecordTarget::File(file.clone()), "nullspace_test").expect("recorder");
    let run = synthetic_run(&rec, "", &model, 400, 10, SeriesLayout::PerGroup);
    let narrow = synthetic_run(&rec, "narrow", &model, 300, 10, SeriesLayout::PerColumn);
    rec.flush().expect("flush");
    drop(rec);
    let q = |t: f64, i: usize| f64::from((0.5 * (t + i as f64).sin()) as f32);
    let rows = common::rrd::scalar_series(&file, "/plots/q");
    assert_eq!(rows.len(), run.steps, "one row per step");
    for (k, (t, v)) in rows.iter().enumerate() {
        let t_k = k as f64 * 1e-3;
        assert!((t - t_k).abs() < 1e-9, "row {k} at t = {t}, expected {t_k}");
        assert_eq!(v.len(), model.nv(), "row {k}");
        for (i, x) in v.iter().enumerate() {
            assert_eq!(*x, q(t_k, i), "q{} at row {k}", i + 1);
        }
    }
    // Runs of equal rows keep their two ends; the latest row at or before every step is
    // the step's value.
    let t_last = (run.steps - 1) as f64 * 1e-3;
    for (e, value) in [
        ("/plots/tau", vec![1.0; model.nv()]),
        ("/plots/lambda", vec![0.0, f64::from(0.01f32)]),
        ("/plots/contact_active", vec![0.0]),
    ] {
        let rows = common::rrd::scalar_series(&file, e);
        let times: Vec<f64> = rows.iter().map(|r| r.0).collect();
        assert_eq!(times, [0.0, t_last], "{e}: the ends of its one run");
        for k in 0..run.steps {
            let at = common::rrd::latest_at(&rows, k as f64 * 1e-3);
            assert_eq!(at, Some(&value[..]), "{e} at step {k}");
        }
    }
    let err = common::rrd::scalar_series(&file, "/plots/task_err");
    for k in 0..run.steps {
        let t = k as f64 * 1e-3;
        let expected = [f64::from((0.01 * t) as f32), f64::from(0.1f32)];
        assert_eq!(
            common::rrd::latest_at(&err, t),
            Some(&expected[..]),
            "step {k}"
        );
    }
    // The tool's entity holds the two derived errors, its position, the desired one and the
    // orientation error, in the order the layout's views pick them by index.
    let chunks = common::rrd::chunks(&file);
    let names = common::rrd::series_names(&chunks, "/plots/ee");
    let tool = [
        "tool_err",
        "ori_angle",
        "ee_x",
        "ee_y",
        "ee_z",
        "ee_xd",
        "ee_yd",
        "ee_zd",
        "ori_eta",
        "ori_eps1",
        "ori_eps2",
        "ori_eps3",
    ];
    assert_eq!(names, tool);
    // Every series entity is drawn point by point: no zoom-dependent aggregation, which
    // draws a drop after a run of equal rows (left out but its ends) as a diagonal from the
    // run's first row.
    for e in [
        "/plots/q",
        "/plots/ee",
        "/plots/contact_force",
        "/narrow/plots/q/3",
    ] {
        let policy = common::rrd::static_u8(&chunks, e, "SeriesLines:aggregation_policy");
        assert_eq!(policy, Some(vec![1]), "{e}: AggregationPolicy::Off");
    }
    let ee = common::rrd::scalar_series(&file, "/plots/ee");
    assert!(!ee.is_empty() && ee.iter().all(|(_, v)| v.len() == tool.len()));
    // The synthetic run's desired tool point is 1 cm above the actual one, its orientation
    // error zero (η = 1): each value under its name.
    for (t, v) in &ee {
        assert!((v[0] - 0.01).abs() < 1e-6, "tool_err at {t}: {}", v[0]);
        assert_eq!((v[1], v[8]), (0.0, 1.0), "ori_angle, ori_eta at {t}");
        assert!((v[7] - v[4] - 0.01).abs() < 1e-6, "ee_zd − ee_z at {t}");
    }
    let q3 = common::rrd::scalar_series(&file, "/narrow/plots/q/3");
    assert_eq!(q3.len(), narrow.steps, "one row per step");
    for (k, (_, v)) in q3.iter().enumerate() {
        assert_eq!(v[..], [q(k as f64 * 1e-3, 2)], "q3 at row {k}");
    }
}

/// Rerun's Python reader and our Rust reader give the same summary of a comparison
/// recording: the same entities, row counts, components and time ranges.
#[test]
fn rust_and_python_readers_agree() {
    let model = common::lwr();
    let file = out_dir().join("cross_check.rrd");
    let _ = std::fs::remove_file(&file);
    let rec = Recorder::new(RecordTarget::File(file.clone()), "nullspace_test").expect("recorder");
    synthetic_run(&rec, "a", &model, 300, 10, SeriesLayout::PerGroup);
    synthetic_run(&rec, "b", &model, 200, 20, SeriesLayout::PerColumn);
    rec.flush().expect("flush");
    drop(rec);
    let Some(py) = common::read_rrd_python(&file) else {
        return;
    };
    let rs = common::read_rrd(&file);
    assert_eq!(rs["recordings"], py["recordings"]);
    let (re, pe) = (
        rs["entities"].as_object().expect("entities"),
        py["entities"].as_object().expect("entities"),
    );
    let keys = |m: &serde_json::Map<String, Value>| m.keys().cloned().collect::<Vec<_>>();
    assert_eq!(keys(re), keys(pe), "the same entities");
    for (path, p) in pe {
        let r = &re[path];
        for field in ["rows", "static_rows", "components"] {
            assert_eq!(r[field], p[field], "{path}: {field}");
        }
        for field in ["t_min", "t_max"] {
            match (r[field].as_f64(), p[field].as_f64()) {
                (Some(a), Some(b)) => assert!((a - b).abs() < 1e-9, "{path}: {field}"),
                (a, b) => assert_eq!(a.is_some(), b.is_some(), "{path}: {field}"),
            }
        }
    }
}
