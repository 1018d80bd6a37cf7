//! Collision avoidance (issue 19): the distances of `sim::Proximity` against brute force for
//! every shape pair of the LWR and the human parts, the row Jacobian against finite
//! differences of the soft minimum of those distances, the repulsive command, the priority property, no
//! allocation, and the avoidance scenes: clearance, tool error and torque continuity at
//! every activation and deactivation.

#[allow(clippy::approx_constant)] // tests/common/mod.rs writes ±3.14 (not our file)
mod common;

use std::collections::BTreeSet;
use std::sync::atomic::AtomicBool;

use common::alloc::allocations;
use common::{lwr, repo, Rng};
use nalgebra::{DVector, Isometry3, Point3, Vector3};
use nullspace::control::{
    Controller, ControllerConfig, ImpedanceVariant, PairGeometry, PairId, Reference, TaskConfig,
};
use nullspace::dynamics::{forward_kinematics, Data};
use nullspace::model::{Geometry, RobotModel};
use nullspace::scene::{run, NoSink, Scene};
use nullspace::sim::{
    EngineConfig, ObstacleHandle, ObstacleMode, ObstacleShape, ObstacleSpec, Proximity, SimWorld,
    SOFT_MIN_SAMPLES, SOFT_MIN_TEMPERATURE,
};

// ---------------------------------------------------------------- brute force geometry

/// Signed distance of `p` (shape frame) to a URDF collision geometry.
fn sdf_link(g: &Geometry, p: &Vector3<f64>) -> f64 {
    match *g {
        Geometry::Capsule { radius, length } => capsule_sdf(p, 0.5 * length, radius),
        Geometry::Sphere { radius } => p.norm() - radius,
        Geometry::Cylinder { radius, length } => {
            let (dx, dz) = (
                (p.x * p.x + p.y * p.y).sqrt() - radius,
                p.z.abs() - 0.5 * length,
            );
            dx.max(dz).min(0.0) + (dx.max(0.0).powi(2) + dz.max(0.0).powi(2)).sqrt()
        }
        _ => unreachable!("the LWR has no box or mesh collider"),
    }
}

/// Signed distance of `p` (part frame) to an obstacle part.
fn sdf_part(s: &ObstacleShape, p: &Vector3<f64>) -> f64 {
    match *s {
        ObstacleShape::Capsule {
            radius,
            half_length,
        } => capsule_sdf(p, half_length, radius),
        ObstacleShape::Sphere { radius } => p.norm() - radius,
        ObstacleShape::Box { half_extents: e } => {
            let q = p.abs() - e;
            q.sup(&Vector3::zeros()).norm() + q.max().min(0.0)
        }
        ObstacleShape::Hull { .. } => unreachable!("the avoidance scenes have no mesh part"),
    }
}

fn capsule_sdf(p: &Vector3<f64>, half: f64, r: f64) -> f64 {
    (p - Vector3::new(0.0, 0.0, p.z.clamp(-half, half))).norm() - r
}

/// Points on the surface of a URDF collision geometry (shape frame), ~0.5 mm error in the
/// brute-force minimum.
fn surface(g: &Geometry) -> Vec<Vector3<f64>> {
    let mut pts = Vec::new();
    let ring = |r: f64, z: f64, pts: &mut Vec<Vector3<f64>>| {
        for i in 0..120 {
            let t = i as f64 / 120.0 * std::f64::consts::TAU;
            pts.push(Vector3::new(r * t.cos(), r * t.sin(), z));
        }
    };
    match *g {
        Geometry::Capsule { radius, length } => {
            for k in 0..=30 {
                ring(radius, -0.5 * length + length * k as f64 / 30.0, &mut pts);
            }
            for k in 1..=30 {
                let phi = k as f64 / 30.0 * std::f64::consts::FRAC_PI_2;
                for s in [-1.0, 1.0] {
                    let z = s * (0.5 * length + radius * phi.sin());
                    ring(radius * phi.cos(), z, &mut pts);
                }
            }
        }
        Geometry::Sphere { radius } => {
            for k in 0..=60 {
                let phi = -std::f64::consts::FRAC_PI_2 + k as f64 / 60.0 * std::f64::consts::PI;
                ring(radius * phi.cos(), radius * phi.sin(), &mut pts);
            }
        }
        Geometry::Cylinder { radius, length } => {
            for k in 0..=10 {
                ring(radius, -0.5 * length + length * k as f64 / 10.0, &mut pts);
            }
            for k in 0..30 {
                for s in [-0.5, 0.5] {
                    ring(radius * k as f64 / 30.0, s * length, &mut pts);
                }
            }
        }
        _ => unreachable!(),
    }
    pts
}

/// The shape kind of body `b`'s colliders.
fn kind(model: &RobotModel, b: usize) -> &'static str {
    match model
        .collisions
        .iter()
        .find(|s| s.body == b)
        .map(|s| &s.geometry)
    {
        Some(Geometry::Capsule { .. }) => "capsule",
        Some(Geometry::Sphere { .. }) => "sphere",
        _ => "cylinder",
    }
}

/// The world placement of every collision shape of body `b` at the FK in `data`.
fn link_shapes<'m>(
    model: &'m RobotModel,
    data: &Data,
    b: usize,
) -> Vec<(Isometry3<f64>, &'m Geometry)> {
    let body = data.body_pose(b);
    model
        .collisions
        .iter()
        .filter(|s| s.body == b)
        .map(|s| (body * s.placement, &s.geometry))
        .collect()
}

/// The world pose of every part of `spec` at `pose`.
fn parts(spec: &ObstacleSpec, pose: &Isometry3<f64>) -> Vec<(Isometry3<f64>, ObstacleShape)> {
    spec.parts
        .iter()
        .map(|p| (p.world_pose(pose), p.shape.clone()))
        .collect()
}

fn sdf_obstacle(parts: &[(Isometry3<f64>, ObstacleShape)], w: &Vector3<f64>) -> f64 {
    parts
        .iter()
        .map(|(x, s)| sdf_part(s, &x.inverse_transform_point(&Point3::from(*w)).coords))
        .fold(f64::INFINITY, f64::min)
}

/// A world with the LWR at `q` and the forearm-and-hand (capsule + box) at `pose`.
/// The controller's avoidance pairs (body, obstacle number) with the obstacles' handles in
/// `sim`.
fn handles(
    sim: &SimWorld,
    pairs: impl Iterator<Item = (usize, usize)>,
) -> Vec<(usize, ObstacleHandle)> {
    pairs
        .map(|(b, o)| (b, sim.obstacle_handle(o).unwrap()))
        .collect()
}

fn world(model: &RobotModel, q: &DVector<f64>, spec: &ObstacleSpec) -> SimWorld {
    let mut sim = SimWorld::new(model, &EngineConfig::default()).unwrap();
    sim.add_obstacle(spec.clone()).unwrap();
    sim.set_state(q, &DVector::zeros(model.nv())).unwrap();
    sim
}

#[test]
fn distances_match_brute_force_for_every_shape_pair() {
    let model = lwr();
    let mut rng = Rng(19);
    let mut data = Data::new(&model);
    let bodies: Vec<usize> = (1..=7).collect();
    let mut seen = BTreeSet::new();
    let mut checked = 0;
    for _case in 0..80 {
        let q = rng.config(&model);
        forward_kinematics(&model, &mut data, &q);
        let near = bodies[(rng.uniform() * 7.0) as usize % 7];
        let pose = rng.pose_around(data.o_p[near], (0.12, 0.3));
        let spec = ObstacleSpec::forearm_and_hand(pose, ObstacleMode::Virtual);
        let sim = world(&model, &q, &spec);
        let ball = sim.obstacle_handle(0).unwrap();
        let pairs: Vec<_> = bodies.iter().map(|&b| (b, ball)).collect();
        let mut prox = Proximity::new(&sim, &pairs).unwrap();
        prox.update(&sim).unwrap();
        let obstacle = parts(&spec, &pose);
        for (p, &b) in prox.pairs().iter().zip(&bodies) {
            let shapes = link_shapes(&model, &data, b);
            let brute = shapes
                .iter()
                .flat_map(|(x, g)| surface(g).into_iter().map(move |s| x * Point3::from(s)))
                .map(|w| sdf_obstacle(&obstacle, &w.coords))
                .fold(f64::INFINITY, f64::min);
            if brute < 0.005 {
                continue; // touching or penetrating: no unique closest points
            }
            let d = p.distance;
            // A cylinder against the box is the one pair left to GJK (both cores curved or
            // flat, no segment): converged to about 1e-5 m; every other pair is exact.
            let gjk = kind(&model, b) == "cylinder" && p.part == 1;
            let tol = if gjk { 2e-5 } else { 1e-8 };
            assert!(
                d <= brute + tol && brute - d < 1e-3,
                "body {b}: distance {d} against brute force {brute}"
            );
            let on_link = shapes
                .iter()
                .map(|(x, g)| {
                    let local = x.inverse_transform_point(&Point3::from(p.link_point));
                    sdf_link(g, &local.coords).abs()
                })
                .fold(f64::INFINITY, f64::min);
            assert!(
                on_link < 1e-7,
                "body {b}: link point off the surface by {on_link}"
            );
            let on_obstacle = sdf_obstacle(&obstacle, &p.obstacle_point).abs();
            assert!(
                on_obstacle < 1e-7,
                "body {b}: obstacle point off by {on_obstacle}"
            );
            assert!((p.normal.norm() - 1.0).abs() < 1e-12);
            let gap = p.link_point - p.obstacle_point - d * p.normal;
            assert!(gap.norm() < 1e-9, "body {b}: points and normal disagree");
            seen.insert((kind(&model, b), ["capsule", "box"][p.part]));
            checked += 1;
        }
    }
    assert!(checked > 200, "{checked} pairs checked");
    for link in ["capsule", "sphere", "cylinder"] {
        for part in ["capsule", "box"] {
            assert!(
                seen.contains(&(link, part)),
                "{link}–{part} never nearest: {seen:?}"
            );
        }
    }
}

// ---------------------------------------------------------------- the controller

fn avoidance_config(activation: f64, safety: f64) -> ControllerConfig {
    ControllerConfig::pseudo_inverse(vec![
        TaskConfig::position("tool").kp(100.0).kd(20.0),
        TaskConfig::avoidance(&["forearm"], activation, safety, 100.0, 20.0),
        TaskConfig::null_space_impedance(ImpedanceVariant::Eq36, 8.0, 4.0).md(3.0),
    ])
}

/// The geometry of every pair of the avoidance task (task 1) from `prox`, by the handles
/// `ids` (of `Controller::pair_ids`, taken once: setting allocates nothing).
fn set_geometry(c: &mut Controller, ids: &[PairId], prox: &Proximity) {
    for (&id, p) in ids.iter().zip(prox.pairs()) {
        c.set_pair_geometry(1, id, p.geometry()).unwrap();
    }
}

fn hold(c: &mut Controller, model: &RobotModel, q: &DVector<f64>) {
    let tool = c.tool_position(model, q);
    c.set_reference(0, Reference::position(tool)).unwrap();
    c.set_reference(2, Reference::joints(q.as_slice())).unwrap();
}

#[test]
fn the_row_jacobian_matches_finite_differences_of_the_soft_distance() {
    let model = lwr();
    let mut rng = Rng(7);
    let mut data = Data::new(&model);
    let n = model.nv();
    let mut checked = 0;
    for _case in 0..12 {
        let q = rng.config(&model);
        forward_kinematics(&model, &mut data, &q);
        let pose = rng.pose_around(data.o_p[4], (0.15, 0.3));
        let spec = ObstacleSpec::forearm_and_hand(pose, ObstacleMode::Virtual);
        let mut sim = world(&model, &q, &spec);
        let mut c = Controller::new(&model, avoidance_config(10.0, 0.0)).unwrap();
        let pairs = handles(&sim, c.avoidance_pairs(1).unwrap());
        let mut prox = Proximity::new(&sim, &pairs).unwrap();
        prox.update(&sim).unwrap();
        let ids: Vec<PairId> = c.pair_ids(1).unwrap().collect();
        set_geometry(&mut c, &ids, &prox);
        hold(&mut c, &model, &q);
        c.step(&model, &q, &DVector::zeros(n), &DVector::zeros(n))
            .unwrap();
        let j = c.task(1).unwrap().j.clone();
        let d0: Vec<f64> = prox.pairs().iter().map(|p| p.distance).collect();
        // The row is the gradient of the soft minimum d̃, within ε ln(candidates) below d.
        for p in prox.pairs() {
            let soft = p.gradient.distance;
            let floor = p.distance - SOFT_MIN_TEMPERATURE * (4.0 * SOFT_MIN_SAMPLES as f64).ln();
            assert!(
                soft >= floor - 1e-12 && soft <= p.distance + 2e-3,
                "d̃ {soft}, d {}",
                p.distance
            );
        }
        let eps = 1e-5;
        for col in 0..n {
            let mut d = [vec![], vec![]];
            for (s, sign) in [1.0, -1.0].iter().enumerate() {
                let mut qe = q.clone();
                qe[col] += sign * eps;
                sim.set_state(&qe, &DVector::zeros(n)).unwrap();
                prox.update(&sim).unwrap();
                d[s] = prox.pairs().iter().map(|p| p.gradient.distance).collect();
            }
            for i in 0..pairs.len() {
                if d0[i] < 0.005 {
                    continue;
                }
                let fd = (d[0][i] - d[1][i]) / (2.0 * eps);
                let err = (fd - j[(i, col)]).abs();
                assert!(
                    err < 1e-4,
                    "pair {i}, joint {col}: J = {}, FD = {fd}",
                    j[(i, col)]
                );
                checked += 1;
            }
        }
    }
    assert!(checked > 300, "{checked} entries checked");
}

/// A pair of body 4 at distance `d` with the normal `n`, the obstacle moving at `v_obs`.
fn synthetic(
    c: &mut Controller,
    model: &RobotModel,
    q: &DVector<f64>,
    d: f64,
    v_obs: Vector3<f64>,
) -> Vector3<f64> {
    let mut data = Data::new(model);
    forward_kinematics(model, &mut data, q);
    let p = data.o_p[4] + data.o_r[4] * Vector3::new(0.0, 0.0, 0.1);
    let n = Vector3::new(0.3, -0.2, 1.0).normalize();
    let g = PairGeometry {
        distance: d,
        link_point: p,
        normal: n,
        couple: Vector3::zeros(),
        obstacle_velocity: v_obs,
        ..PairGeometry::FAR
    };
    let ids: Vec<PairId> = c.pair_ids(1).unwrap().collect();
    for id in ids {
        c.set_pair_geometry(1, id, PairGeometry::FAR).unwrap();
    }
    let pair = c.pair_id(1, 4, 0).unwrap();
    c.set_pair_geometry(1, pair, g).unwrap();
    n
}

#[test]
fn the_avoidance_task_leaves_the_task_above_unchanged() {
    let model = lwr();
    let n = model.nv();
    let q = DVector::from_vec(vec![1.37, -0.82, 0.30, -2.06, 0.22, 1.87, 2.17]);
    let qd = DVector::from_vec(vec![0.1, -0.2, 0.3, 0.1, -0.1, 0.2, 0.0]);
    let zero = DVector::zeros(n);
    let mut with = Controller::new(&model, avoidance_config(0.15, 0.05)).unwrap();
    let mut without = Controller::new(
        &model,
        ControllerConfig::pseudo_inverse(vec![
            TaskConfig::position("tool").kp(100.0).kd(20.0),
            TaskConfig::null_space_impedance(ImpedanceVariant::Eq36, 8.0, 4.0).md(3.0),
        ]),
    )
    .unwrap();
    for c in [&mut with, &mut without] {
        let tool = c.tool_position(&model, &q) + Vector3::new(0.01, -0.02, 0.005);
        c.set_reference(0, Reference::position(tool)).unwrap();
    }
    with.set_reference(2, Reference::joints(&[0.0; 7])).unwrap();
    without
        .set_reference(1, Reference::joints(&[0.0; 7]))
        .unwrap();
    // Inside the safety distance and approaching: the row is fully active and pushes.
    synthetic(&mut with, &model, &q, 0.02, Vector3::new(0.0, 0.0, -0.3));
    let a = with.step(&model, &q, &qd, &zero).unwrap().qdd.clone();
    let b = without.step(&model, &q, &qd, &zero).unwrap().qdd.clone();
    let j1 = with.task(0).unwrap().j.clone();
    let (xa, xb) = (&j1 * &a, &j1 * &b);
    assert!(
        (&xa - &xb).amax() < 1e-9,
        "tool acceleration changed: {xa} vs {xb}"
    );
    assert!((&a - &b).amax() > 1e-2, "the avoidance task did nothing");
    let ad = with.task(1).unwrap().avoidance().unwrap();
    assert!(ad.h.iter().any(|&h| h == 1.0));
}

/// The LWR holding its tool at a fixed configuration with the avoidance stack, and the row
/// of body 4's pair.
struct Held {
    model: RobotModel,
    q: DVector<f64>,
    zero: DVector<f64>,
    c: Controller,
    row: usize,
}

fn held() -> Held {
    let model = lwr();
    let q = DVector::from_vec(vec![1.37, -0.82, 0.30, -2.06, 0.22, 1.87, 2.17]);
    let zero = DVector::zeros(model.nv());
    let mut c = Controller::new(&model, avoidance_config(0.15, 0.05)).unwrap();
    hold(&mut c, &model, &q);
    let row = c
        .avoidance_pairs(1)
        .unwrap()
        .position(|(b, _)| b == 4)
        .unwrap();
    Held {
        model,
        q,
        zero,
        c,
        row,
    }
}

#[test]
fn the_command_is_repulsive_only() {
    let Held {
        model,
        q,
        zero,
        mut c,
        row,
    } = held();
    // Between safety and activation, the obstacle moving away: active, asks for nothing.
    let away = -0.2 * Vector3::new(0.3, -0.2, 1.0).normalize();
    synthetic(&mut c, &model, &q, 0.1, away);
    let out = c.step(&model, &q, &zero, &zero).unwrap().qdd.clone();
    let td = c.task(1).unwrap();
    let ad = td.avoidance().unwrap();
    assert!(ad.h[row] > 0.0 && ad.h[row] < 1.0, "h = {}", ad.h[row]);
    assert_eq!(
        td.command[row], 0.0,
        "a receding obstacle is not pulled towards"
    );
    assert_eq!(td.qdd.amax(), 0.0, "nothing asked, nothing added");
    assert!(out.amax() < 1e-9, "at rest on target: q̈ = 0");
    // Approaching inside safety: pushes with k_P (d_s − d) + k_D |ḋ|.
    let towards = 0.2 * Vector3::new(0.3, -0.2, 1.0).normalize();
    synthetic(&mut c, &model, &q, 0.03, towards);
    c.step(&model, &q, &zero, &zero).unwrap();
    let td = c.task(1).unwrap();
    let expected = 100.0 * 0.02 + 20.0 * 0.2;
    assert!(
        (td.command[row] - expected).abs() < 1e-9,
        "{}",
        td.command[row]
    );
    let j = td.j.row(row).clone_owned();
    let pushed = (&j * c.output().qdd.clone())[0];
    assert!(
        pushed > 0.5 * expected,
        "the link accelerates away: {pushed}"
    );
}

#[test]
fn the_activation_is_smooth_from_safety_to_activation() {
    let mut s = held();
    let mut h = |d: f64| {
        synthetic(&mut s.c, &s.model, &s.q, d, Vector3::zeros());
        s.c.step(&s.model, &s.q, &s.zero, &s.zero).unwrap();
        s.c.task(1).unwrap().avoidance().unwrap().h[s.row]
    };
    assert_eq!(h(0.04), 1.0);
    assert_eq!(h(0.05), 1.0);
    assert_eq!(h(0.15), 0.0);
    assert_eq!(h(0.2), 0.0);
    assert!((h(0.10) - 0.5).abs() < 1e-12);
    // Zero slope at both ends (C¹; the quintic smoothstep is C²).
    assert!((1.0 - h(0.0501)) < 1e-8 && h(0.1499) < 1e-8);
    let mut last = 1.0;
    for k in 0..=100 {
        let v = h(0.05 + 0.001 * k as f64);
        assert!(v <= last + 1e-15, "monotone");
        last = v;
    }
}

#[test]
fn a_step_with_avoidance_allocates_nothing() {
    let model = lwr();
    let n = model.nv();
    let q = DVector::from_vec(vec![1.37, -0.82, 0.30, -2.06, 0.22, 1.87, 2.17]);
    let (qd, zero) = (DVector::from_element(n, 0.1), DVector::zeros(n));
    let pose = Isometry3::translation(0.25, 0.2, 0.6);
    let spec = ObstacleSpec::forearm_and_hand(pose, ObstacleMode::Virtual);
    let sim = world(&model, &q, &spec);
    let mut c = Controller::new(&model, avoidance_config(0.5, 0.05)).unwrap();
    let pairs = handles(&sim, c.avoidance_pairs(1).unwrap());
    let mut prox = Proximity::new(&sim, &pairs).unwrap();
    hold(&mut c, &model, &q);
    prox.update(&sim).unwrap();
    let ids: Vec<PairId> = c.pair_ids(1).unwrap().collect();
    set_geometry(&mut c, &ids, &prox);
    c.step(&model, &q, &qd, &zero).unwrap();
    let count = allocations(|| {
        for _ in 0..3 {
            prox.update(&sim).unwrap();
            set_geometry(&mut c, &ids, &prox);
            std::hint::black_box(c.step(&model, &q, &qd, &zero).unwrap());
        }
    });
    assert_eq!(count, 0, "{count} allocations");
    let ad = c.task(1).unwrap().avoidance().unwrap();
    assert!(
        ad.any_active(),
        "the pairs are active: the whole resolution ran"
    );
}

// ---------------------------------------------------------------- the scenes

struct Run {
    rows: Vec<Vec<f64>>,
    columns: Vec<String>,
    summary: nullspace::record::Summary,
}

fn run_scene(name: &str) -> Run {
    let scene = Scene::load(&repo(&format!("scenes/{name}.toml")), &[]).unwrap();
    let out = run(&scene, None, &mut NoSink, &AtomicBool::new(false)).unwrap();
    assert!(out.stopped.is_none(), "{name}: {:?}", out.stopped);
    let t = &out.trace;
    Run {
        rows: (0..t.len()).map(|i| t.row(i).to_vec()).collect(),
        columns: t.columns().to_vec(),
        summary: out.summary,
    }
}

impl Run {
    fn col(&self, name: &str) -> usize {
        self.columns.iter().position(|c| c == name).unwrap()
    }

    /// The largest per-step change of any joint torque within ±5 steps of every change of
    /// any pair's activation between zero and non-zero; the number of such changes.
    fn torque_step_at_activations(&self) -> (f64, usize) {
        let tau: Vec<usize> = (1..=7).map(|j| self.col(&format!("tau{j}"))).collect();
        let acts: Vec<usize> = (0..self.columns.len())
            .filter(|&i| self.columns[i].starts_with("act_"))
            .collect();
        let step = |k: usize| {
            let (a, b) = (&self.rows[k - 1], &self.rows[k]);
            tau.iter().map(|&j| (b[j] - a[j]).abs()).fold(0.0, f64::max)
        };
        let (mut worst, mut events) = (0.0f64, 0);
        for k in 1..self.rows.len() {
            for &i in &acts {
                if (self.rows[k][i] > 0.0) != (self.rows[k - 1][i] > 0.0) {
                    events += 1;
                    let lo = k.saturating_sub(5).max(1);
                    let hi = (k + 5).min(self.rows.len() - 1);
                    worst = (lo..=hi).map(step).fold(worst, f64::max);
                }
            }
        }
        (worst, events)
    }

    /// [`Run::torque_step_at_activations`], asserting the bound (at least 4 changes,
    /// no step above 1 N·m near any of them), and printed with
    /// [`Run::torque_step_without_contact`], which it returns.
    fn smooth_at_activations(&self, name: &str) -> f64 {
        let (worst, events) = self.torque_step_at_activations();
        assert!(events >= 4, "{name}: {events} activations");
        assert!(
            worst <= 1.0,
            "{name}: torque step {worst} N·m near an activation"
        );
        let smooth = self.torque_step_without_contact();
        println!("{name}: largest torque step {worst} N·m near {events} activations, {smooth} N·m without contact");
        smooth
    }

    /// The largest per-step change of any joint torque over every step without contact (in
    /// the row and the one before): the avoidance's own smoothness, activations or not.
    fn torque_step_without_contact(&self) -> f64 {
        let tau: Vec<usize> = (1..=7).map(|j| self.col(&format!("tau{j}"))).collect();
        let act = self.col("contact_active");
        (1..self.rows.len())
            .filter(|&k| self.rows[k][act] == 0.0 && self.rows[k - 1][act] == 0.0)
            .flat_map(|k| tau.iter().map(move |&j| (k, j)))
            .map(|(k, j)| (self.rows[k][j] - self.rows[k - 1][j]).abs())
            .fold(0.0, f64::max)
    }
}

#[test]
fn avoid_forearm_keeps_clear_with_the_tool_on_its_line() {
    let run = run_scene("avoid_forearm");
    let (d, act) = (run.col("dist_forearm"), run.col("contact_active"));
    let min = run.rows.iter().map(|r| r[d]).fold(f64::INFINITY, f64::min);
    assert!(min > 0.05 - 0.005, "closest approach {min} m");
    assert!(run.rows.iter().all(|r| r[act] == 0.0), "no contact");
    assert!(
        run.summary.ee_err_max < 1e-4,
        "tool error {}",
        run.summary.ee_err_max
    );
    let smooth = run.smooth_at_activations("avoid_forearm");
    assert!(smooth <= 1.0, "torque step {smooth} N·m");
    let c = &run.summary.avoidance[0];
    assert_eq!(c.obstacle, "forearm");
    assert!((c.min_distance - min).abs() < 1e-12 && c.time_below_safety == 0.0);
    // Without avoidance the same forearm presses on the arm.
    let twin = run_scene("avoid_forearm_noavoid");
    let d = twin.col("dist_forearm");
    let min = twin.rows.iter().map(|r| r[d]).fold(f64::INFINITY, f64::min);
    assert!(min < 0.0 && twin.summary.contact_peak > 10.0, "{min} m");
    assert!(twin.summary.avoidance[0].time_below_safety > 1.0);
}

#[test]
fn avoid_flange_keeps_its_torques_smooth_while_the_flange_rows_are_active() {
    let run = run_scene("avoid_flange");
    assert!(run.summary.contact_time > 0.5, "contact happens");
    // While the flange's rows are fully active their direction is continuous too (the soft
    // minimum of sim/soft_min.rs; 11.9 N·m steps with the exact closest point).
    let smooth = run.smooth_at_activations("avoid_flange");
    assert!(smooth <= 1.0, "torque step {smooth} N·m without contact");
}

/// The first row in contact.
fn first_contact(run: &Run) -> usize {
    let c = run.col("contact_active");
    run.rows.iter().position(|r| r[c] > 0.0).unwrap()
}

#[test]
fn avoid_then_comply_yields_once_the_null_space_runs_out() {
    let run = run_scene("avoid_then_comply");
    assert!(run.summary.contact_time > 0.5, "contact happens");
    // The elbow escapes until joint bounds hold it: contact comes with bounds active.
    let k = first_contact(&run);
    let held = run.rows[k][run.col("limits_active")];
    assert!(held >= 1.0, "{held} bounds active at first contact");
    // On link 4: τ_ext on joint 4, none beyond it (rows in contact).
    let tau_ext: Vec<usize> = (1..=7).map(|j| run.col(&format!("tau_ext{j}"))).collect();
    let on_link_4 = run
        .rows
        .iter()
        .filter(|r| r[tau_ext[3]].abs() > 0.5 && tau_ext[4..].iter().all(|&j| r[j].abs() < 0.05))
        .count();
    assert!(on_link_4 > 500, "{on_link_4} steps pressed on link 4");
    // Within the joint limits (bounded by [controller.limits], margin 0.025), no stop hit,
    // the tool on its line.
    let limits = run.summary.limits.as_ref().unwrap();
    assert!(
        limits.position_margin_min > 0.025 - 1e-3,
        "{}",
        limits.position_margin_min
    );
    assert_eq!(limits.stops_hit, 0);
    assert!(
        run.summary.ee_err_max < 2e-4,
        "tool error {}",
        run.summary.ee_err_max
    );
    // Elsewhere the bounded resolution's own switching of its working set steps the torque
    // (docs/avoidance.md, issue 16): reported, not bounded here.
    run.smooth_at_activations("avoid_then_comply");
    // Without avoidance the forearm reaches the elbow sooner.
    let twin = run_scene("avoid_then_comply_noavoid");
    assert!(twin.rows[first_contact(&twin)][0] < run.rows[k][0] - 0.2);
}

#[test]
fn the_recording_shows_distances_activations_and_segments() {
    let file = common::scratch("avoidance").join("avoid_forearm.rrd");
    let out = common::scene_ok(&[
        "run",
        "scenes/avoid_forearm.toml",
        "--duration",
        "6",
        "--save",
        file.to_str().unwrap(),
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("forearm min distance"), "{text}");
    assert!(text.contains("forearm time < 0.050 m"), "{text}");
    let summary = common::read_rrd(&file);
    let entities = summary["entities"].as_object().unwrap();
    assert!(
        entities.contains_key("/world/clearance"),
        "{:?}",
        entities.keys()
    );
    // One entity per group: `plots/distance` holds one series per obstacle (here one),
    // `plots/activation` one per pair, in the CSV's order (`act_link_1_forearm`, …).
    let dist = common::rrd::scalar_series(&file, "/plots/distance");
    // One distance per control step, but for the rows inside runs of equal values.
    assert!(dist.len() <= 6000 && dist.last().is_some_and(|r| (r.0 - 5.999).abs() < 1e-9));
    assert!(dist.iter().all(|(_, v)| v.len() == 1));
    let act = common::rrd::scalar_series(&file, "/plots/activation");
    assert!(act.len() <= 6000 && act.last().is_some_and(|r| (r.0 - 5.999).abs() < 1e-9));
    // The series are named after the CSV columns.
    let names = common::rrd::series_names(&common::rrd::chunks(&file), "/plots/activation");
    assert_eq!(act.first().map(|(_, v)| v.len()), Some(names.len()));
    for link in ["link_1", "link_4", "link_7"] {
        let name = format!("act_{link}_forearm");
        assert!(names.contains(&name), "{name} in {names:?}");
    }
    let link_4 = names.iter().position(|n| n == "act_link_4_forearm");
    let link_4 = link_4.expect("link 4's pair");
    assert!(act.iter().any(|(_, v)| v[link_4] > 0.1), "link 4 activates");
    assert!(dist.iter().all(|(_, v)| v[0] > 0.045));
    // The per-obstacle figures of the summary, as the document `/clearance`: the closest
    // approach is the smallest recorded distance.
    let min = dist.iter().map(|(_, v)| v[0]).fold(f64::INFINITY, f64::min);
    let doc: Vec<String> = common::rrd::chunks(&file)
        .iter()
        .filter(|(bp, c)| !bp && c.entity_path().to_string() == "/clearance")
        .flat_map(|(_, c)| common::rrd::chunk_strings(c, "TextDocument:text"))
        .collect();
    let row = format!("| forearm | {min:.4} | 0.000 | 0.050 |");
    assert!(doc.iter().any(|d| d.contains(&row)), "{row} not in {doc:?}");
    assert!(text.contains(&format!("{min:.4} m")), "{text}");
}
