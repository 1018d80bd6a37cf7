//! One controller step including the dynamics update (FK, derivatives, CRBA, Cholesky,
//! `C q̇ + g`), for the two cases of Section 7 on the LWR.
//!
//! - `controller/case1_step`: position, orientation, joint 3, damped treatment of Eq. (30)
//!   with the posture term on task 3 (pseudo-inverse).
//! - `controller/case2_step`: position + null-space impedance with `τ_msr`, Eq. (32).
//! - `controller/case1_step_limits`: `case1_step` with every bound of `[controller.limits]`
//!   (position, velocity, torque) at a state where none binds (the check alone).
//! - `controller/case1_step_limits_binding`: the same at a state near the bounds where they
//!   can be met, bind and scale a task (the first such of the random states of the worst
//!   case below; the state is printed).
//! - `controller/case1_step_limits_infeasible`: joint 6 past its margin moving on towards its
//!   stop at 1 rad/s: the bounds alone cannot be met, the box rows are relaxed.
//! - the worst case of the bounded step over 10⁵ random near-bound states (Case I and II):
//!   median, p99, max printed, and the slowest state timed again alone.
//! - `controller/case2_step_transition`: Case II while its null-space impedance is inserted
//!   below the tool (issue 31; both orders resolved each step);
//!   `controller/case2_step_insert_orientation`: Case II while the tool's orientation is
//!   inserted between the position and the impedance; `controller/case2_step_orientation`:
//!   those three tasks without a transition.
//! - `controller/dynamics_update`: the dynamics update alone (for reference).
//! - `controller/case2_step_avoidance`: Case II with an avoidance task between position and
//!   impedance (issue 19): two obstacles (the forearm-and-hand and a torso), every link with
//!   a collider (seven: 14 pairs), every pair active (activation distance 1.5 m: the worst
//!   case, the whole weighted resolution runs).
//! - `sim/proximity_two_obstacles`: those 14 distance queries of `sim::Proximity` on the
//!   engine's colliders (7 link bodies, 8 colliders, against 3 obstacle parts).
//! - `sim/proximity_box_part`, `sim/proximity_hull_part`: the 7 distance queries of the
//!   LWR's link bodies (8 colliders: capsules, cylinders, a ball) against one obstacle part
//!   at the same pose, a box (0.1 × 0.06 × 0.3 m) or a convex hull (the Panda's `link4`
//!   collision mesh); `sim/proximity_panda_hull_part`: the Panda's 7 link hulls against that
//!   hull (hull–hull GJK only).
//! - `sim/self_proximity_lwr_all`: the link–link distances of self-collision avoidance
//!   (`sim::SelfProximity`) for every non-adjacent pair of the LWR's links with colliders
//!   (21 pairs: what `self_collision = true` takes with the engine's stops off), at a folded
//!   elbow, with the scene's cutoff at the activation distance (0.1 m: pairs whose
//!   containing capsules are farther apart take those capsules' distance);
//!   `sim/self_proximity_lwr_pruned`: the pairs `self_collision = true` keeps at 0.1 m over
//!   the joint ranges, the same cutoff; `sim/self_proximity_lwr_all_exact`: all 21 pairs
//!   queried exactly (no cutoff).
//! - `controller/case2_step_self_avoidance`: the tool position, self-collision avoidance of
//!   those 21 pairs, every one active (activation distance 1.5 m), and the null-space
//!   impedance: the controller's share of a self-collision step at its worst.
//! - `controller/clik_step`: one step of the CLIK reference generator of the Case II
//!   scenes (`scenes/case2_*.toml`, pose task along the line, dt = 1 ms, the default
//!   integrator ABM4), from t = 5 s; `controller/clik_step_rk4`: the same with RK4.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{DVector, Isometry3, Vector3};
use nullspace::control::*;
use nullspace::model::{MeshData, RobotModel};
use nullspace::sim::{
    collider_triangles, EngineConfig, MeshCollision, ObstacleMode, ObstaclePart, ObstacleShape,
    ObstacleSpec, Proximity, SelfProximity, SimWorld,
};

#[path = "common/cases.rs"]
mod cases;
use cases::{case1, case2, lwr, q0, PERIOD};

/// A random near-bound state (joints near their bounds and moving towards them, as in
/// `worst_case`) where the bounds can be met, bind, and scale a task.
fn binding_state(model: &RobotModel, c: &mut Controller) -> Option<(DVector<f64>, DVector<f64>)> {
    let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
    let n = model.nv();
    let tau_msr = DVector::zeros(n);
    for _ in 0..10_000 {
        let (q, qd) = near_bound(model, &mut seed);
        c.step(model, &q, &qd, &tau_msr).ok()?;
        let r = c.limit_report()?;
        if r.feasible && r.active > 0 && r.scales.iter().any(|s| *s < 1.0) {
            return Some((q, qd));
        }
    }
    None
}

/// A state with each joint, at random, near a bound and moving towards it (40 %) or inside.
fn near_bound(model: &RobotModel, seed: &mut u64) -> (DVector<f64>, DVector<f64>) {
    let mut uniform = |lo: f64, hi: f64| {
        *seed ^= *seed << 13;
        *seed ^= *seed >> 7;
        *seed ^= *seed << 17;
        lo + (hi - lo) * ((*seed >> 11) as f64 / (1u64 << 53) as f64)
    };
    let n = model.nv();
    let (mut q, mut qd) = (DVector::zeros(n), DVector::zeros(n));
    for i in 0..n {
        let l = &model.joints[i].limits;
        let (lo, hi) = (l.lower + 0.05, l.upper - 0.05);
        if uniform(0.0, 1.0) < 0.4 {
            let (d, v) = (uniform(0.0, 0.03), uniform(0.0, 0.8) * l.velocity);
            (q[i], qd[i]) = if uniform(0.0, 1.0) < 0.5 {
                (hi - d, v)
            } else {
                (lo + d, -v)
            };
        } else {
            (q[i], qd[i]) = (uniform(lo, hi), uniform(-0.3, 0.3) * l.velocity);
        }
    }
    (q, qd)
}

/// The distribution of one bounded step's time over `count` random binding states (joints
/// near their bounds and moving towards them, as in `tests/limits.rs`): median, p99, max,
/// printed (criterion times one state; this finds the slow ones).
fn worst_case(model: &RobotModel, name: &str, config: ControllerConfig, count: usize) {
    let mut c =
        Controller::with_limits(model, config, &LimitsConfig::all(), PERIOD).expect("limits");
    let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
    let n = model.nv();
    let tau_msr = DVector::zeros(n);
    let mut times = Vec::with_capacity(count);
    let mut binding = 0;
    let (mut slowest, mut slowest_state) = (0.0, (DVector::zeros(n), DVector::zeros(n)));
    for _ in 0..count {
        let (q, qd) = near_bound(model, &mut seed);
        let _ = c.set_reference(0, Reference::position(Vector3::new(0.0, -0.39, 0.61)));
        let start = std::time::Instant::now();
        let out = c
            .step(model, black_box(&q), black_box(&qd), &tau_msr)
            .expect("step");
        black_box(out.tau[0]);
        let t = start.elapsed().as_nanos() as f64 * 1e-3;
        times.push(t);
        if t > slowest {
            (slowest, slowest_state) = (t, (q.clone(), qd.clone()));
        }
        let r = c.limit_report().expect("limits");
        binding += usize::from(r.active > 0 || r.scales.iter().any(|s| *s < 1.0));
    }
    times.sort_by(f64::total_cmp);
    let at = |p: f64| times[((times.len() - 1) as f64 * p) as usize];
    // The slowest state again, 200 times: its own cost, without the machine's hiccups.
    let again = (0..200)
        .map(|_| {
            let start = std::time::Instant::now();
            let out = c.step(model, &slowest_state.0, &slowest_state.1, &tau_msr);
            black_box(out.is_ok());
            start.elapsed().as_nanos() as f64 * 1e-3
        })
        .fold(f64::INFINITY, f64::min);
    eprintln!(
        "controller/{name} over {count} random states ({binding} binding): median {:.2} µs, p99 {:.2} µs, max {:.2} µs (that state again: {again:.2} µs, fastest of 200)",
        at(0.5),
        at(0.99),
        at(1.0)
    );
}

/// Benchmarks `c.step` at the fixed state `[q, q̇, τ_msr]` under `name`.
fn bounded_step(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    c: &mut Controller,
    [q, qd, tau_msr]: [&DVector<f64>; 3],
) {
    let model = lwr();
    group.bench_function(name, |b| {
        b.iter(|| {
            let out = c
                .step(&model, black_box(q), black_box(qd), black_box(tau_msr))
                .expect("step");
            black_box(out.tau[0]);
        })
    });
}

fn bench(c: &mut Criterion) {
    let model = lwr();
    let q = q0();
    let qd = DVector::from_column_slice(&[0.1, -0.2, 0.05, 0.3, -0.1, 0.2, 0.1]);
    let tau_msr = DVector::from_element(7, 0.3);
    // Consecutive iterations alternate between q and q + 0.01 (`k` flips): the dynamics
    // skip the joint transforms of the `q` they have just seen, and a control loop never
    // repeats one.
    let qs = [q.add_scalar(0.01), q.clone()];
    let mut k = 0;
    let mut group = c.benchmark_group("controller");
    let mut c1 = Controller::new(&model, case1()).expect("case I config");
    let p_d = Vector3::new(0.0, -0.39, 0.61);
    let v_d = Vector3::new(0.01, 0.0, 0.0);
    c1.set_reference(
        0,
        Reference::Position {
            p: p_d,
            v: v_d,
            a: Vector3::zeros(),
        },
    )
    .expect("ref");
    let qi = nalgebra::UnitQuaternion::from_matrix(&nalgebra::Matrix3::new(
        -0.866, -0.5, 0.0, 0.5, -0.866, 0.0, 0.0, 0.0, 1.0,
    ));
    c1.set_reference(1, Reference::orientation(qi))
        .expect("ref");
    c1.set_reference(2, Reference::joints(&[0.4])).expect("ref");
    group.bench_function("case1_step", |b| {
        b.iter(|| {
            k ^= 1;
            let out = c1
                .step(
                    &model,
                    black_box(&qs[k]),
                    black_box(&qd),
                    black_box(&tau_msr),
                )
                .expect("step");
            black_box(out.tau[0]);
        })
    });
    let limits = LimitsConfig::all();
    let mut c1l = Controller::with_limits(&model, case1(), &limits, PERIOD).expect("case I limits");
    c1l.set_reference(
        0,
        Reference::Position {
            p: p_d,
            v: v_d,
            a: Vector3::zeros(),
        },
    )
    .expect("ref");
    c1l.set_reference(1, Reference::orientation(qi))
        .expect("ref");
    c1l.set_reference(2, Reference::joints(&[0.4]))
        .expect("ref");
    bounded_step(
        &mut group,
        "case1_step_limits",
        &mut c1l,
        [&q, &qd, &tau_msr],
    );
    // A state beyond recovery: joint 6 past its margin, moving on towards its stop; the
    // bounds alone cannot be met (the box rows are relaxed).
    let mut qb = q.clone();
    qb[5] = 2.08;
    let mut qdb = qd.clone();
    qdb[5] = 1.0;
    c1l.step(&model, &qb, &qdb, &tau_msr).expect("step");
    eprintln!("case1_step_limits_infeasible: {:?}", c1l.limit_report());
    bounded_step(
        &mut group,
        "case1_step_limits_infeasible",
        &mut c1l,
        [&qb, &qdb, &tau_msr],
    );
    // A binding state the bounds can meet, with a task scaled: the first such of the
    // random near-bound states of `worst_case`.
    let (qf, qdf) = binding_state(&model, &mut c1l).expect("a feasible binding state");
    eprintln!(
        "case1_step_limits_binding at q = {:?}, q̇ = {:?}: {:?}",
        qf.as_slice(),
        qdf.as_slice(),
        c1l.limit_report()
    );
    bounded_step(
        &mut group,
        "case1_step_limits_binding",
        &mut c1l,
        [&qf, &qdf, &tau_msr],
    );
    let mut c2 = Controller::new(&model, case2()).expect("case II config");
    c2.set_reference(0, Reference::position(p_d)).expect("ref");
    c2.set_reference(1, Reference::joints(q.as_slice()))
        .expect("ref");
    group.bench_function("case2_step", |b| {
        step_in_turn(b, &mut c2, &model, &qs, &qd, &tau_msr)
    });
    // Case II in a transition (issue 31): its null-space impedance inserted below the tool
    // (both orders resolved each step: the tool alone, then the tool and the impedance with
    // the impedance's share faded), over a transition long enough to last the whole
    // benchmark (the cost does not depend on how far it is).
    let mut c2i_cfg = case2();
    c2i_cfg.tasks[1].active = false;
    let mut c2i = Controller::with_period(&model, c2i_cfg, PERIOD).expect("case II transition");
    c2i.set_reference(0, Reference::position(p_d)).expect("ref");
    c2i.set_reference(1, Reference::joints(q.as_slice()))
        .expect("ref");
    c2i.insert(1, 1, 1e9).expect("insert");
    group.bench_function("case2_step_transition", |b| {
        step_in_turn(b, &mut c2i, &model, &qs, &qd, &tau_msr)
    });
    // Case II while a third task, the tool's orientation, is inserted between the position
    // and the impedance.
    let mut c2t_cfg = case2();
    let orientation = TaskConfig::orientation("tool").kp(60.0).kd(15.0).inactive();
    c2t_cfg.tasks.insert(1, orientation);
    let mut c2t = Controller::with_period(&model, c2t_cfg, PERIOD).expect("case II transition");
    c2t.set_reference(0, Reference::position(p_d)).expect("ref");
    c2t.set_reference(1, Reference::orientation(qi))
        .expect("ref");
    c2t.set_reference(2, Reference::joints(q.as_slice()))
        .expect("ref");
    c2t.insert(1, 1, 1e9).expect("insert");
    group.bench_function("case2_step_insert_orientation", |b| {
        step_in_turn(b, &mut c2t, &model, &qs, &qd, &tau_msr)
    });
    // The same three tasks without a transition, for reference.
    let mut c3_cfg = case2();
    c3_cfg
        .tasks
        .insert(1, TaskConfig::orientation("tool").kp(60.0).kd(15.0));
    let mut c3 = Controller::new(&model, c3_cfg).expect("case II + orientation");
    c3.set_reference(0, Reference::position(p_d)).expect("ref");
    c3.set_reference(1, Reference::orientation(qi))
        .expect("ref");
    c3.set_reference(2, Reference::joints(q.as_slice()))
        .expect("ref");
    group.bench_function("case2_step_orientation", |b| {
        step_in_turn(b, &mut c3, &model, &qs, &qd, &tau_msr)
    });
    // Case II with every bound, joint 2 moving into its upper bound (2.044 with the margin)
    // at 0.9 rad/s from 2.03: the braking row binds and the impedance gives way.
    let mut c2l = Controller::with_limits(&model, case2(), &limits, PERIOD).expect("limits");
    c2l.set_reference(0, Reference::position(p_d)).expect("ref");
    c2l.set_reference(1, Reference::joints(q.as_slice()))
        .expect("ref");
    let (mut q2, mut qd2) = (q.clone(), qd.clone());
    (q2[1], qd2[1]) = (2.03, 0.9);
    c2l.step(&model, &q2, &qd2, &tau_msr).expect("step");
    let r = c2l.limit_report().expect("limits");
    assert!(
        r.feasible && r.active > 0,
        "case II binding state does not bind: {r:?}"
    );
    bounded_step(
        &mut group,
        "case2_step_limits_binding",
        &mut c2l,
        [&q2, &qd2, &tau_msr],
    );
    // Reference: the dynamics update alone that every step performs first.
    let mut data = nullspace::dynamics::Data::new(&model);
    group.bench_function("dynamics_update", |b| {
        b.iter(|| {
            use nullspace::dynamics::*;
            k ^= 1;
            let q = black_box(&qs[k]);
            forward_kinematics(&model, &mut data, q);
            forward_kinematics_derivatives(&model, &mut data, black_box(&qd));
            crba(&model, &mut data, q);
            factor_mass_matrix(&mut data).expect("M positive definite");
            nonlinear_effects(&model, &mut data, q, &qd);
            black_box(data.nle[0]);
        })
    });
    for (name, integrator) in [("clik_step", "abm4"), ("clik_step_rk4", "rk4")] {
        let clik = clik(&model, integrator);
        group.bench_function(name, |b| {
            b.iter_batched_ref(
                || clik.clone(),
                |c| {
                    c.step(&model, black_box(1e-3)).expect("CLIK step");
                    black_box(c.qdd()[0]);
                },
                criterion::BatchSize::SmallInput,
            )
        });
    }
    group.finish();
    worst_case(&model, "case1_step_limits_binding", case1(), 100_000);
    worst_case(&model, "case2_step_limits_binding", case2(), 100_000);
}

fn avoidance_config() -> ControllerConfig {
    ControllerConfig::pseudo_inverse(vec![
        TaskConfig::position("tool").kp(100.0).kd(20.0),
        TaskConfig::avoidance(&["forearm", "torso"], 1.5, 0.05, 100.0, 20.0),
        TaskConfig::null_space_impedance(ImpedanceVariant::Eq32, 8.0, 4.0).md(3.0),
    ])
}

/// The LWR at `q` with the forearm and hand at the side of link 4 and a torso behind it.
fn avoidance_world(model: &RobotModel, q: &DVector<f64>) -> SimWorld {
    let mut sim = SimWorld::new(model, &EngineConfig::default()).expect("world");
    let arm = Isometry3::translation(0.3, 0.1, 0.6);
    let torso = Isometry3::translation(-0.4, 0.3, 0.6);
    sim.add_obstacle(ObstacleSpec::forearm_and_hand(arm, ObstacleMode::Virtual))
        .expect("forearm");
    sim.add_obstacle(ObstacleSpec::torso(torso, ObstacleMode::Virtual))
        .expect("torso");
    sim.set_state(q, &DVector::zeros(7)).expect("state");
    sim
}

fn avoidance(c: &mut Criterion) {
    let model = lwr();
    let q = q0();
    let qd = DVector::from_column_slice(&[0.1, -0.2, 0.05, 0.3, -0.1, 0.2, 0.1]);
    let tau_msr = DVector::from_element(7, 0.3);
    let sim = avoidance_world(&model, &q);
    let mut ctl = Controller::new(&model, avoidance_config()).expect("config");
    let pairs: Vec<_> = (ctl.avoidance_pairs(1).expect("avoidance"))
        .map(|(b, o)| (b, sim.obstacle_handle(o).expect("obstacle")))
        .collect();
    assert_eq!(pairs.len(), 14);
    let mut prox = Proximity::new(&sim, &pairs).expect("proximity");
    prox.update(&sim).expect("distances");
    let ids: Vec<PairId> = ctl.pair_ids(1).expect("avoidance").collect();
    for (id, p) in ids.into_iter().zip(prox.pairs()) {
        ctl.set_pair_geometry(1, id, p.geometry())
            .expect("geometry");
    }
    ctl.set_reference(0, Reference::position(Vector3::new(0.0, -0.39, 0.61)))
        .expect("ref");
    ctl.set_reference(2, Reference::joints(q.as_slice()))
        .expect("ref");
    ctl.step(&model, &q, &qd, &tau_msr).expect("step");
    let active = ctl.task(1).and_then(|t| t.avoidance()).expect("data");
    assert!(
        active.h.iter().all(|&h| h > 0.0),
        "every pair active: {}",
        active.h
    );
    let mut group = c.benchmark_group("controller");
    // Two states in turn, as in every controller bench: the kinematics are not reused.
    let qs = [q.clone(), q.add_scalar(0.01)];
    group.bench_function("case2_step_avoidance", |b| {
        step_in_turn(b, &mut ctl, &model, &qs, &qd, &tau_msr)
    });
    group.finish();
    let mut group = c.benchmark_group("sim");
    group.bench_function("proximity_two_obstacles", |b| {
        b.iter(|| {
            prox.update(black_box(&sim)).expect("distances");
            black_box(prox.pairs()[0].distance);
        })
    });
    group.finish();
}

/// The CLIK generator of `scenes/case2_engine_msr.toml` with `integrator`, advanced to
/// t = 5 s (mid-line).
fn clik(model: &RobotModel, integrator: &str) -> nullspace::trajectory::Clik {
    let config: nullspace::trajectory::ClikConfig = toml::from_str(&format!(
        r#"
        integrator = "{integrator}"
        posture = [1.1707963267948966, 0.0, 0.4, -1.5707963267948966, 0.0, 1.5707963267948966, 2.0943951023931953]
        kp = 100.0
        kd = 20.0
        kn = 16.0
        dn = 8.0
        [task]
        kind = "pose"
        position = {{ kind = "line", from = [0.0, -0.39, 0.61], to = [0.085, -0.085, 0.597], time_law = {{ shape = "quintic", duration = 10.0 }} }}
        orientation = {{ kind = "constant", rotation = [[-0.866, -0.5, 0.0], [0.5, -0.866, 0.0], [0.0, 0.0, 1.0]] }}
        "#,
    ))
    .expect("CLIK config parses");
    let mut clik = config
        .build("reference", model, &q0(), 0.0)
        .expect("CLIK config builds");
    for k in 1..=5000 {
        clik.advance_to(model, k as f64 * 1e-3).expect("CLIK step");
    }
    clik
}

/// Times `ctl.step` at the two states `qs` in turn, so that no call reuses the kinematics
/// of the one before (`Data` keeps the joint transforms of an unchanged `q`).
fn step_in_turn(
    b: &mut criterion::Bencher<'_>,
    ctl: &mut Controller,
    model: &RobotModel,
    qs: &[DVector<f64>; 2],
    qd: &DVector<f64>,
    tau_msr: &DVector<f64>,
) {
    let mut k = 0;
    b.iter(|| {
        k ^= 1;
        let out = ctl
            .step(model, black_box(&qs[k]), black_box(qd), black_box(tau_msr))
            .expect("step");
        black_box(out.tau[0]);
    })
}

/// The LWR with its elbow folded (`q_4 = 2.2`, the engine's stops off), at rest.
fn folded() -> DVector<f64> {
    DVector::from_column_slice(&[0.0, 0.3, 0.0, 2.2, 0.0, 0.5, 0.0])
}

fn self_avoidance(c: &mut Criterion) {
    let model = lwr();
    let q = folded();
    let cfg = EngineConfig {
        self_collision: true,
        joint_limits: false,
        ..EngineConfig::default()
    };
    let mut sim = SimWorld::new(&model, &cfg).expect("world");
    sim.set_state(&q, &DVector::zeros(7)).expect("state");
    let all = self_collision_candidates(&model);
    assert_eq!(all.len(), 21);
    let pruned = self_collision_pairs(&model, 0.1);
    let mut group = c.benchmark_group("sim");
    for (name, pairs, cutoff) in [
        ("self_proximity_lwr_all", &all, 0.1),
        ("self_proximity_lwr_pruned", &pruned, 0.1),
        ("self_proximity_lwr_all_exact", &all, f64::INFINITY),
    ] {
        let mut prox = SelfProximity::new(&sim, pairs)
            .expect("self proximity")
            .with_cutoff(cutoff);
        prox.update(&sim).expect("distances");
        let near = prox.pairs().iter().filter(|p| p.exact).count();
        eprintln!("{name}: {near} of {} pairs queried exactly", pairs.len());
        group.bench_function(name, |b| {
            b.iter(|| {
                prox.update(black_box(&sim)).expect("distances");
                black_box(prox.pairs()[0].distance);
            })
        });
    }
    group.finish();
    eprintln!(
        "self-collision pairs of the LWR: {} candidates, {} kept at 0.1 m over the joint ranges: {:?}",
        all.len(),
        pruned.len(),
        pruned
    );
    let names: Vec<(String, String)> = all
        .iter()
        .map(|&(a, b)| (model.bodies[a].name.clone(), model.bodies[b].name.clone()))
        .collect();
    let refs: Vec<(&str, &str)> = names
        .iter()
        .map(|(a, b)| (a.as_str(), b.as_str()))
        .collect();
    let mut ctl = Controller::new(
        &model,
        ControllerConfig::pseudo_inverse(vec![
            TaskConfig::position("tool").kp(100.0).kd(20.0),
            TaskConfig::avoidance(&[], 1.5, 0.05, 100.0, 20.0).self_collision(&refs),
            TaskConfig::null_space_impedance(ImpedanceVariant::Eq32, 8.0, 4.0).md(3.0),
        ]),
    )
    .expect("config");
    let mut prox = SelfProximity::new(&sim, &all).expect("self proximity");
    prox.update(&sim).expect("distances");
    let ids: Vec<PairId> = ctl.self_pair_ids(1).expect("avoidance").collect();
    for (id, p) in ids.into_iter().zip(prox.pairs()) {
        ctl.set_pair_geometry(1, id, p.geometry())
            .expect("geometry");
    }
    let qd = DVector::from_column_slice(&[0.1, -0.2, 0.05, 0.3, -0.1, 0.2, 0.1]);
    let tau_msr = DVector::from_element(7, 0.3);
    let mut data = nullspace::dynamics::Data::new(&model);
    nullspace::dynamics::forward_kinematics(&model, &mut data, &q);
    let tool = model.frame_id("tool").expect("tool");
    ctl.set_reference(0, Reference::position(data.of_p[tool]))
        .expect("ref");
    ctl.set_reference(2, Reference::joints(q.as_slice()))
        .expect("ref");
    ctl.step(&model, &q, &qd, &tau_msr).expect("step");
    let active = ctl.task(1).and_then(|t| t.avoidance()).expect("data");
    assert!(
        active.h.iter().all(|&h| h > 0.0),
        "every pair active: {}",
        active.h
    );
    let mut group = c.benchmark_group("controller");
    let qs = [q.clone(), q.add_scalar(0.01)];
    group.bench_function("case2_step_self_avoidance", |b| {
        step_in_turn(b, &mut ctl, &model, &qs, &qd, &tau_msr)
    });
    group.finish();
}

/// The LWR's (or the Panda's) links against one obstacle of `part` at a pose among them.
fn one_part_world(model: &RobotModel, q: &DVector<f64>, part: ObstaclePart) -> SimWorld {
    let mut sim = SimWorld::new(model, &EngineConfig::default()).expect("world");
    let spec = ObstacleSpec::new("part", ObstacleMode::Virtual)
        .part(part)
        .pose(Isometry3::translation(0.3, 0.1, 0.6));
    sim.add_obstacle(spec).expect("obstacle");
    sim.set_state(q, &DVector::zeros(model.nv()))
        .expect("state");
    sim
}

/// The convex hull of the Panda's `link4` collision mesh.
fn link4_hull() -> ObstaclePart {
    let stl = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/robots/panda/example-robot-data/robots/panda_description/meshes/collision/link4.stl"
    );
    let mesh = MeshData::load(stl, &Vector3::repeat(1.0)).expect("mesh");
    let (vertices, triangles) = collider_triangles(&mesh, MeshCollision::ConvexHull).expect("hull");
    ObstaclePart::new(
        "hull",
        ObstacleShape::Hull {
            vertices: vertices.into(),
            triangles: triangles.into(),
        },
    )
}

fn hull_parts(c: &mut Criterion) {
    let lwr = lwr();
    let panda_urdf = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/robots/panda/example-robot-data/robots/panda_description/urdf/panda.urdf"
    );
    let paths =
        nullspace::model::MeshPaths::new(std::path::Path::new(panda_urdf).parent().expect("dir"))
            .package_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/robots/panda"));
    let panda = RobotModel::from_urdf_file_with_meshes(panda_urdf, "panda_hand_tcp", &paths)
        .expect("Panda");
    let ready = DVector::from_vec(vec![0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]);
    let cases = [
        (
            "proximity_box_part",
            &lwr,
            q0(),
            ObstaclePart::cuboid("box", 0.05, 0.03, 0.15),
        ),
        ("proximity_hull_part", &lwr, q0(), link4_hull()),
        ("proximity_panda_hull_part", &panda, ready, link4_hull()),
    ];
    let mut group = c.benchmark_group("sim");
    for (name, model, q, part) in cases {
        let sim = one_part_world(model, &q, part);
        let h = sim.obstacle_handle(0).expect("obstacle");
        let pairs: Vec<_> = (1..=model.nv()).map(|b| (b, h)).collect();
        let mut prox = Proximity::new(&sim, &pairs).expect("proximity");
        prox.update(&sim).expect("distances");
        group.bench_function(name, |b| {
            b.iter(|| {
                prox.update(black_box(&sim)).expect("distances");
                black_box(prox.pairs()[0].distance);
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench, avoidance, self_avoidance, hull_parts);
criterion_main!(benches);
