//! What the recording shows is what the engine collides: the obstacle geometry the recording
//! derives ([`recorded_obstacles`]: every part's shape, placed at the snapshot's obstacle pose
//! times the part's placement) equals Rapier's colliders (shape and world pose from the
//! collider set) at several times of a run whose obstacle moves and touches the robot.

mod common;

use common::rrd::chunks;

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use nullspace::record::{Obstacle, RecordTarget, Recorder, Snapshot, Trace};
use nullspace::scene::{recorded_obstacles, run_spec, RecordSink, RunSink, Runner, Scene};
use nullspace::sim::{ObstacleShape, SimWorld};
use rapier3d_f64::prelude::Collider;
use rerun::components::{HalfSize3D, Length, Radius, Translation3D};
use rerun::log::Chunk;

/// Keeps the last snapshot.
#[derive(Default)]
struct LastSnapshot(Option<Snapshot>);

impl RunSink for LastSnapshot {
    fn snapshot(&mut self, snapshot: &Snapshot, _trace: &Trace) {
        self.0 = Some(snapshot.clone());
    }
}

/// A collider's pose in the world, in nalgebra.
fn collider_pose(c: &Collider) -> Isometry3<f64> {
    let p = c.position();
    let (t, r) = (p.translation, p.rotation);
    Isometry3::from_parts(
        Translation3::new(t.x, t.y, t.z),
        UnitQuaternion::new_normalize(Quaternion::new(r.w, r.x, r.y, r.z)),
    )
}

/// Checks that `shape` at `pose` (what the recording draws) is collider `c`: the same kind
/// and sizes, the same surface in the world (capsule segment ends, sphere centre, box
/// corners within 1 nm).
fn assert_same(what: &str, shape: &ObstacleShape, pose: &Isometry3<f64>, c: &Collider) {
    let engine = collider_pose(c);
    let close = |a: Point3<f64>, b: Point3<f64>| {
        assert!(
            (a - b).norm() < 1e-9,
            "{what}: drawn at {a}, collides at {b}"
        )
    };
    let s = c.shape();
    match *shape {
        ObstacleShape::Capsule {
            radius,
            half_length,
        } => {
            let cap = s
                .as_capsule()
                .unwrap_or_else(|| panic!("{what}: not a capsule"));
            assert!((cap.radius - radius).abs() < 1e-12, "{what}: radius");
            let (a, b) = (cap.segment.a, cap.segment.b);
            let ends = [Point3::new(a.x, a.y, a.z), Point3::new(b.x, b.y, b.z)];
            for (z, e) in [-half_length, half_length].into_iter().zip(ends) {
                close(pose * Point3::new(0.0, 0.0, z), engine * e);
            }
        }
        ObstacleShape::Sphere { radius } => {
            let ball = s.as_ball().unwrap_or_else(|| panic!("{what}: not a ball"));
            assert!((ball.radius - radius).abs() < 1e-12, "{what}: radius");
            close(pose * Point3::origin(), engine * Point3::origin());
        }
        ObstacleShape::Box { half_extents: e } => {
            let cub = s.as_cuboid().unwrap_or_else(|| panic!("{what}: not a box"));
            let h = cub.half_extents;
            assert!(
                (Vector3::new(h.x, h.y, h.z) - e).norm() < 1e-12,
                "{what}: size"
            );
            for corner in 0..8 {
                let sign = |bit: usize| if corner & bit == 0 { -1.0 } else { 1.0 };
                let p = Point3::new(sign(1) * e.x, sign(2) * e.y, sign(4) * e.z);
                close(pose * p, engine * p);
            }
        }
        ObstacleShape::Hull { ref vertices, .. } => {
            let hull = s
                .as_convex_polyhedron()
                .unwrap_or_else(|| panic!("{what}: not a convex polyhedron"));
            assert_eq!(hull.points().len(), vertices.len(), "{what}: vertices");
            for v in vertices.iter() {
                let near = hull.points().iter().any(|p| {
                    let p = Point3::new(p.x, p.y, p.z);
                    (pose * v - engine * p).norm() < 1e-9
                });
                assert!(near, "{what}: drawn vertex {v} does not collide");
            }
        }
    }
}

/// Every part of every recorded obstacle against the engine's collider of that part.
fn assert_recording_is_engine(obstacles: &[Obstacle], snapshot: &Snapshot, sim: &SimWorld) {
    assert_eq!(snapshot.obstacles.len(), obstacles.len());
    for (h, (o, frame)) in sim
        .obstacle_handles()
        .zip(obstacles.iter().zip(&snapshot.obstacles))
    {
        let handles = sim.obstacle_colliders(h).unwrap();
        assert_eq!(
            handles.len(),
            o.parts.len(),
            "{}: one collider per part",
            o.name
        );
        for (part, h) in o.parts.iter().zip(handles) {
            let what = format!("t = {} s, {}", snapshot.t, o.part_entity(part));
            let c = &sim.physics().colliders[*h];
            assert_same(&what, &part.shape, &part.world_pose(frame), c);
        }
    }
}

/// Case II with the engine's contact: the forearm and hand come down onto the arm, press and
/// leave; at ten snapshots over the run the recording draws exactly what collides.
#[test]
fn recorded_obstacles_are_the_engine_colliders_while_they_move() {
    let scene = Scene::load(&common::repo("scenes/case2_engine_msr.toml"), &[]).unwrap();
    let obstacles = recorded_obstacles(&scene);
    let names: Vec<Vec<&str>> = obstacles
        .iter()
        .map(|o| o.parts.iter().map(|p| p.name.as_str()).collect())
        .collect();
    assert_eq!(names, [["forearm", "hand"]], "the hand is drawn too");
    let mut runner = Runner::new(&scene, Some(20.0)).unwrap();
    let mut sink = LastSnapshot::default();
    let (mut checked, mut moved) = (0, 0.0_f64);
    let mut first: Option<Isometry3<f64>> = None;
    while !runner.is_done() {
        let k = runner.steps_taken();
        runner.step(&mut sink).unwrap();
        if k.is_multiple_of(2000) {
            let snap = sink.0.as_ref().expect("a snapshot at this step");
            assert_eq!(snap.t, k as f64 * scene.file.engine.dt);
            assert_recording_is_engine(&obstacles, snap, runner.sim());
            let f = snap.obstacles[0];
            let f0 = *first.get_or_insert(f);
            moved = moved.max((f.translation.vector - f0.translation.vector).norm());
            checked += 1;
        }
    }
    assert_eq!(checked, 10);
    assert!(moved > 0.05, "the obstacle moved {moved} m");
    // The forearm capsule sits 15 cm below the wrist (the obstacle frame), as it collides.
    let arm = &obstacles[0].parts[0];
    assert_eq!(
        arm.placement.translation.vector,
        Vector3::new(0.0, 0.0, -0.15)
    );
}

/// The ideal-contact scenes draw their one forearm capsule where the ideal contact measures
/// penetration (the engine's virtual collider).
#[test]
fn ideal_contact_scene_draws_its_virtual_forearm() {
    let scene = Scene::load(&common::repo("scenes/case2_ideal_msr.toml"), &[]).unwrap();
    let obstacles = recorded_obstacles(&scene);
    assert_eq!(obstacles.len(), 1);
    assert_eq!(obstacles[0].parts.len(), 1);
    let mut runner = Runner::new(&scene, Some(13.0)).unwrap();
    let mut sink = LastSnapshot::default();
    while !runner.is_done() {
        let k = runner.steps_taken();
        runner.step(&mut sink).unwrap();
        if k.is_multiple_of(3000) {
            assert_recording_is_engine(&obstacles, sink.0.as_ref().unwrap(), runner.sim());
        }
    }
}

/// A part's entity path with the shape and world pose of its engine collider.
type Collided = (String, ObstacleShape, Isometry3<f64>);

/// Records into a file and keeps the last snapshot.
struct RecordAndKeep {
    rec: RecordSink,
    last: LastSnapshot,
}

impl RunSink for RecordAndKeep {
    fn snapshot(&mut self, snapshot: &Snapshot, trace: &Trace) {
        self.rec.snapshot(snapshot, trace);
        self.last.snapshot(snapshot, trace);
    }
    fn event(&mut self, event: &nullspace::record::Event) {
        self.rec.event(event);
    }
    fn step(&mut self, step: &nullspace::record::StepRecord<'_>) {
        self.rec.step(step);
    }
}

/// One component batch of an entity, read back: `(sim_time s or None when static, batch)`.
fn batches<C: rerun::Component>(
    chunks: &[(bool, Chunk)],
    path: &str,
    component: &'static str,
) -> Vec<(Option<f64>, Vec<C>)> {
    let mut out = Vec::new();
    for (_, c) in chunks
        .iter()
        .filter(|(bp, c)| !bp && c.entity_path().to_string() == path)
    {
        let times: Vec<Option<f64>> =
            match c.timelines().iter().find(|(n, _)| n.as_str() == "sim_time") {
                Some((_, col)) => col
                    .times_raw()
                    .iter()
                    .map(|t| Some(*t as f64 / 1e9))
                    .collect(),
                None => vec![None; c.num_rows()],
            };
        for (row, t) in times.into_iter().enumerate() {
            if let Some(b) = c.component_batch::<C>(component.into(), row) {
                out.push((t, b.expect("component decodes")));
            }
        }
    }
    out
}

/// The one static batch of `component` at `path`.
fn static_batch<C: rerun::Component>(
    chunks: &[(bool, Chunk)],
    path: &str,
    component: &'static str,
) -> Vec<C> {
    let mut b = batches::<C>(chunks, path, component);
    b.retain(|(t, _)| t.is_none());
    assert_eq!(b.len(), 1, "{path}: one static {component}");
    b.pop().map(|(_, v)| v).unwrap_or_default()
}

/// A recorded transform (translation, quaternion) as an isometry.
/// The shape recorded at a part's entity, read back in its own frame.
fn recorded_shape(chunks: &[(bool, Chunk)], path: &str) -> ObstacleShape {
    let f = |x: f32| x as f64;
    let lengths = batches::<Length>(chunks, path, "Capsules3D:lengths");
    if !lengths.is_empty() {
        let len = f(lengths[0].1[0].0 .0);
        let r = static_batch::<Radius>(chunks, path, "Capsules3D:radii");
        let base = static_batch::<Translation3D>(chunks, path, "Capsules3D:translations");
        // Rerun's capsule runs from its translation along +z: centred on the part's frame.
        assert!(
            (f(base[0].0 .0[2]) + 0.5 * len).abs() < 1e-6,
            "{path}: capsule centred"
        );
        return ObstacleShape::Capsule {
            radius: f(r[0].0 .0),
            half_length: 0.5 * len,
        };
    }
    let boxes = batches::<HalfSize3D>(chunks, path, "Boxes3D:half_sizes");
    if let Some((_, b)) = boxes.first() {
        let [x, y, z] = b[0].0 .0;
        return ObstacleShape::Box {
            half_extents: Vector3::new(f(x), f(y), f(z)),
        };
    }
    let balls = static_batch::<HalfSize3D>(chunks, path, "Ellipsoids3D:half_sizes");
    ObstacleShape::Sphere {
        radius: f(balls[0].0 .0[0]),
    }
}

/// The world surface points of a shape at `pose` (capsule ends, sphere centre, box corners)
/// and its sizes.
fn surface(shape: &ObstacleShape, pose: &Isometry3<f64>) -> (Vec<Point3<f64>>, Vec<f64>) {
    match *shape {
        ObstacleShape::Capsule {
            radius,
            half_length,
        } => (
            vec![
                pose * Point3::new(0.0, 0.0, -half_length),
                pose * Point3::new(0.0, 0.0, half_length),
            ],
            vec![radius, half_length],
        ),
        ObstacleShape::Sphere { radius } => (vec![pose * Point3::origin()], vec![radius]),
        ObstacleShape::Box { half_extents: e } => (
            (0..8)
                .map(|c: usize| {
                    let s = |bit: usize| if c & bit == 0 { -1.0 } else { 1.0 };
                    pose * Point3::new(s(1) * e.x, s(2) * e.y, s(4) * e.z)
                })
                .collect(),
            vec![e.x, e.y, e.z],
        ),
        ObstacleShape::Hull { ref vertices, .. } => {
            (vertices.iter().map(|v| pose * v).collect(), Vec::new())
        }
    }
}

/// The recording of Case II with the engine's contact, read back from the `.rrd`: every
/// part's entity holds the engine's shape, and its frame (the obstacle's transform at the
/// snapshot times the part's static placement) puts it where the engine's collider was at
/// that time (within the f32 precision of the recording).
#[test]
fn the_rrd_draws_the_engine_colliders() {
    let scene = Scene::load(&common::repo("scenes/case2_engine_msr.toml"), &[]).unwrap();
    let obstacles = recorded_obstacles(&scene);
    let duration = 14.0;
    let file = common::scratch("engine_geometry").join("case2_engine_msr.rrd");
    let recorder = Recorder::new(RecordTarget::File(file.clone()), "engine_geometry").unwrap();
    let spec = run_spec(&scene, "", &obstacles, duration);
    let mut sink = RecordAndKeep {
        rec: RecordSink::new(recorder.run(&spec).unwrap().streaming(14_000)),
        last: LastSnapshot::default(),
    };
    // The engine's colliders (shape, world pose) of every part at five snapshot times.
    let mut engine: Vec<(f64, Vec<Collided>)> = Vec::new();
    let mut runner = Runner::new(&scene, Some(duration)).unwrap();
    while !runner.is_done() {
        let k = runner.steps_taken();
        runner.step(&mut sink).unwrap();
        if k.is_multiple_of(3000) {
            let t = sink.last.0.as_ref().unwrap().t;
            let sim = runner.sim();
            let mut parts = Vec::new();
            for (oh, o) in sim.obstacle_handles().zip(&obstacles) {
                for (part, h) in o.parts.iter().zip(sim.obstacle_colliders(oh).unwrap()) {
                    let c = &sim.physics().colliders[*h];
                    parts.push((
                        format!("/{}", o.part_entity(part)),
                        part.shape.clone(),
                        collider_pose(c),
                    ));
                }
            }
            engine.push((t, parts));
        }
    }
    let outcome = runner.finish(None, &mut sink);
    assert!(
        sink.rec.finish(&outcome.trace).is_none(),
        "recording written"
    );
    recorder.flush().expect("flush");
    drop(recorder);

    let chunks = chunks(&file);
    // Where the viewer draws each part: its own transform resolution (`re_tf`), which takes
    // a transform from one row, not each component's latest value.
    let viewer = common::viewer::ViewerPoses::open(&file);
    for o in &obstacles {
        let frame_path = format!("/{}", o.entity());
        for (t, parts) in &engine {
            for (path, shape, collider) in parts.iter().filter(|p| p.0.starts_with(&frame_path)) {
                let pose = viewer
                    .entity(path, *t)
                    .unwrap_or_else(|| panic!("{path}: the viewer has no pose at t = {t}"));
                let drawn = recorded_shape(&chunks, path);
                let (pd, sd) = surface(&drawn, &pose.isometry());
                let (pe, se) = surface(shape, collider);
                assert_eq!(
                    std::mem::discriminant(&drawn),
                    std::mem::discriminant(shape),
                    "{path}"
                );
                for (a, b) in sd.iter().zip(&se) {
                    assert!((a - b).abs() < 1e-6, "{path}: size {a} drawn, {b} collides");
                }
                for (a, b) in pd.iter().zip(&pe) {
                    assert!(
                        (a - b).norm() < 1e-5,
                        "{path} at t = {t}: drawn at {a}, collides at {b}"
                    );
                }
            }
        }
    }
}
