//! Self-collision in the engine (issue 17): with `[engine] self_collision = true`, two
//! non-adjacent links driven into each other touch, push apart and are reported as contacts;
//! with the default (`false`) they pass through each other; adjacent links never touch.

mod common;

use nalgebra::DVector;
use nullspace::dynamics::{gravity_torque, Data};
use nullspace::sim::{EngineConfig, SimWorld};

/// Elbow (joint 4) angle the fold drives to, past the LWR's 2.09 rad stop (the stops are
/// off): 20° between upper arm and forearm, where link 5's capsule overlaps links 2 and 3.
const FOLD: f64 = 2.8;

/// What one fold of the LWR showed.
struct Fold {
    /// Largest elbow angle reached (rad).
    q4_max: f64,
    /// Steps with at least one link–link contact.
    self_contact_steps: usize,
    /// Largest link–link contact force in one step (N).
    peak_force: f64,
    /// Every link–link contact's body pair (lower index first).
    pairs: Vec<(usize, usize)>,
    /// Largest norm of the step's summed contact forces (N): each contact is reported on
    /// both links, equal and opposite, so the sum vanishes.
    net_max: f64,
}

/// Folds the LWR's elbow to [`FOLD`] in 1 s (gravity compensated, PD on every joint to
/// `q* = (0, 0.3, 0, FOLD, 0, 0, 0)` from `q4 = 1.0`) with the engine's stops off.
fn fold(self_collision: bool) -> Fold {
    let model = common::lwr();
    let cfg = EngineConfig {
        self_collision,
        joint_limits: false,
        ..EngineConfig::default()
    };
    let mut sim = SimWorld::new(&model, &cfg).unwrap();
    let target = DVector::from_vec(vec![0.0, 0.3, 0.0, FOLD, 0.0, 0.0, 0.0]);
    let mut q = target.clone();
    q[3] = 1.0;
    let mut qd = DVector::zeros(7);
    sim.set_state(&q, &qd).unwrap();
    let mut data = Data::new(&model);
    let colliders = sim.robot_colliders().to_vec();
    let body_of = |h| colliders.iter().find(|(c, _)| *c == h).map(|&(_, b)| b);
    let mut out = Fold {
        q4_max: q[3],
        self_contact_steps: 0,
        peak_force: 0.0,
        pairs: Vec::new(),
        net_max: 0.0,
    };
    let mut tau = DVector::zeros(7);
    for _ in 0..1000 {
        gravity_torque(&model, &mut data, &q);
        for k in 0..7 {
            tau[k] = data.g[k] + 60.0 * (target[k] - q[k]) - 8.0 * qd[k];
        }
        sim.apply_joint_torques(&tau).unwrap();
        sim.step().unwrap();
        sim.read_state(&mut q, &mut qd).unwrap();
        out.q4_max = out.q4_max.max(q[3]);
        let mut force = 0.0;
        let net: nalgebra::Vector3<f64> = sim.contacts().iter().map(|c| c.force).sum();
        out.net_max = out.net_max.max(net.norm());
        for c in sim.contacts() {
            assert!(c.obstacle.is_none(), "no obstacle in this world");
            let other = body_of(c.other).expect("the other collider is a link's");
            out.pairs.push((c.body.min(other), c.body.max(other)));
            force += c.force.norm();
        }
        if !sim.contacts().is_empty() {
            out.self_contact_steps += 1;
        }
        out.peak_force = out.peak_force.max(force);
    }
    out.pairs.sort_unstable();
    out.pairs.dedup();
    out
}

/// With self-collision on, the forearm (link 5) meets the upper arm: contacts between
/// non-adjacent links only, with force, and the elbow stops short of the fold; off, the
/// links pass through each other and the elbow reaches it.
#[test]
fn non_adjacent_links_collide_only_with_self_collision() {
    let on = fold(true);
    let off = fold(false);
    eprintln!(
        "self_collision on: elbow max {:.3} rad, {} steps in contact, peak {:.1} N, pairs {:?}, net {:.1e} N; \
         off: elbow max {:.3} rad, {} steps",
        on.q4_max, on.self_contact_steps, on.peak_force, on.pairs, on.net_max, off.q4_max, off.self_contact_steps
    );
    assert_eq!(off.self_contact_steps, 0, "{:?}", off.pairs);
    assert!(
        off.q4_max > FOLD - 0.02,
        "off: the elbow folds: {}",
        off.q4_max
    );
    assert!(
        on.self_contact_steps > 100,
        "on: {} steps",
        on.self_contact_steps
    );
    assert!(on.peak_force > 1.0, "on: {} N", on.peak_force);
    assert!(
        on.q4_max < FOLD - 0.1,
        "on: the links stop the fold: {}",
        on.q4_max
    );
    assert!(!on.pairs.is_empty());
    assert!(
        on.net_max < 1e-9 * on.peak_force,
        "equal and opposite on the two links: {} N",
        on.net_max
    );
    for (a, b) in &on.pairs {
        assert!(b - a >= 2, "adjacent links {a} and {b} in contact");
    }
}
