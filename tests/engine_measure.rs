//! Measurements for choosing the engine defaults (run with `--ignored --nocapture`):
//! energy drift of a passive swing against substeps, and the cost of one engine step.

mod common;

use std::time::Instant;

use nalgebra::{DVector, Isometry3};
use nullspace::dynamics::*;
use nullspace::sim::*;

fn energy(
    model: &nullspace::model::RobotModel,
    data: &mut Data,
    q: &DVector<f64>,
    qd: &DVector<f64>,
) -> f64 {
    forward_kinematics(model, data, q);
    crba(model, data, q);
    kinetic_energy(data, qd) + potential_energy(model, data)
}

/// The start of the passive swing (and of the step timing): at rest, gravity does the rest.
fn swing_q0() -> DVector<f64> {
    DVector::from_vec(vec![0.3, 1.2, -0.4, -0.8, 0.5, 1.0, 0.2])
}

/// `E(5 s) − E0` of the passive swing for both Coriolis integrations, dt and substeps.
#[test]
#[ignore]
fn energy_drift_of_a_passive_swing() {
    let model = common::lwr();
    let mut data = Data::new(&model);
    let q0 = swing_q0();
    let modes = [CoriolisIntegration::Explicit, CoriolisIntegration::Implicit];
    for (coriolis, dt, substeps) in modes
        .into_iter()
        .flat_map(|c| [1e-3, 5e-4].map(|dt| (c, dt)))
        .flat_map(|(c, dt)| [1, 2, 4, 8].map(|s| (c, dt, s)))
    {
        let mut sim = swing_world(&model, &q0, coriolis, dt, substeps);
        let (mut q, mut qd) = (q0.clone(), DVector::zeros(7));
        let e0 = energy(&model, &mut data, &q, &qd);
        let (mut worst, mut emin, mut gain): (f64, f64, f64) = (0.0, e0, 0.0);
        let steps = (5.0 / dt).round() as usize;
        for _ in 0..steps {
            sim.apply_joint_torques(&DVector::zeros(7)).unwrap();
            sim.step().unwrap();
            sim.read_state(&mut q, &mut qd).unwrap();
            forward_kinematics(&model, &mut data, &q);
            let v = potential_energy(&model, &data);
            emin = emin.min(v);
            let de = energy(&model, &mut data, &q, &qd) - e0;
            worst = worst.max(de.abs());
            gain = gain.max(de);
        }
        let e5 = energy(&model, &mut data, &q, &qd) - e0;
        println!(
            "{coriolis:?} dt {dt:e} substeps {substeps}: E(5 s) − E0 = {e5:+.4e} J, max |ΔE| = {worst:.4e} J, max gain {gain:.2e} J \
             (swing energy E0 − V_min = {:.3} J)",
            e0 - emin
        );
    }
}

/// The passive swing's world: `q0` at rest, no hard stops (the swing passes the URDF stops:
/// with them its energy goes into the stops).
fn swing_world(
    model: &nullspace::model::RobotModel,
    q0: &DVector<f64>,
    coriolis: CoriolisIntegration,
    dt: f64,
    substeps: usize,
) -> SimWorld {
    let cfg = EngineConfig {
        dt,
        substeps,
        coriolis,
        joint_limits: false,
        ..EngineConfig::default()
    };
    let mut sim = SimWorld::new(model, &cfg).unwrap();
    sim.set_state(q0, &DVector::zeros(7)).unwrap();
    sim
}

/// The same swing for 60 s at 1 ms: `E(t) − E0` every 5 s, implicit and explicit at 4
/// substeps and explicit at 16 (the explicit one gains energy; a step whose state diverges
/// is an error, printed with its time).
#[test]
#[ignore]
fn energy_of_a_minute_of_passive_swing() {
    let model = common::lwr();
    let mut data = Data::new(&model);
    let q0 = swing_q0();
    let runs = [
        (CoriolisIntegration::Implicit, 4),
        (CoriolisIntegration::Explicit, 4),
        (CoriolisIntegration::Explicit, 16),
    ];
    for (coriolis, substeps) in runs {
        let mut sim = swing_world(&model, &q0, coriolis, 1e-3, substeps);
        let (mut q, mut qd) = (q0.clone(), DVector::zeros(7));
        let e0 = energy(&model, &mut data, &q, &qd);
        let mut line = format!("{coriolis:?}, {substeps} substeps, E(t) − E0 every 5 s (J):");
        for k in 1..=60_000 {
            sim.apply_joint_torques(&DVector::zeros(7)).unwrap();
            if let Err(e) = sim.step() {
                line += &format!(" diverged at t = {:.3} s ({e})", k as f64 * 1e-3);
                break;
            }
            sim.read_state(&mut q, &mut qd).unwrap();
            if k % 5000 == 0 {
                line += &format!(" {:+.2}", energy(&model, &mut data, &q, &qd) - e0);
            }
        }
        println!("{line}");
    }
}

#[test]
#[ignore]
fn engine_step_time() {
    let model = common::lwr();
    let q0 = swing_q0();
    for substeps in [1, 4] {
        for obstacles in [false, true] {
            let cfg = EngineConfig {
                substeps,
                ..EngineConfig::default()
            };
            let mut sim = SimWorld::new(&model, &cfg).unwrap();
            if obstacles {
                let coupled = ObstacleMode::Coupled(Coupling::default());
                sim.add_obstacle(ObstacleSpec::forearm_and_hand(
                    Isometry3::translation(0.6, 0.6, 0.5),
                    coupled,
                ))
                .unwrap();
                sim.add_obstacle(ObstacleSpec::torso(
                    Isometry3::translation(-0.8, 0.8, 0.5),
                    coupled,
                ))
                .unwrap();
            }
            sim.set_state(&q0, &DVector::zeros(7)).unwrap();
            let mut data = Data::new(&model);
            let (mut q, mut qd) = (q0.clone(), DVector::zeros(7));
            let n = 3000;
            let mut t_step = 0.0;
            let start = Instant::now();
            for _ in 0..n {
                gravity_torque(&model, &mut data, &q);
                sim.apply_joint_torques(&data.g).unwrap();
                let s = Instant::now();
                sim.step().unwrap();
                t_step += s.elapsed().as_secs_f64();
                sim.read_state(&mut q, &mut qd).unwrap();
            }
            let total = start.elapsed().as_secs_f64();
            println!(
                "substeps {substeps}, obstacles {obstacles}: step {:.1} µs, loop {:.1} µs",
                t_step / n as f64 * 1e6,
                total / n as f64 * 1e6
            );
        }
    }
}
