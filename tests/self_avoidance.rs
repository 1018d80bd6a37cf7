//! Self-collision avoidance (issue 34): the link–link rows of the avoidance task, the pairs
//! `self_collision = true` takes, the engine's self-contacts made visible, the fold scene
//! and its twin, and the bad input.

mod common;

use std::sync::atomic::AtomicBool;

use common::{lwr, repo};
use nalgebra::DVector;
use nullspace::control::{
    self_collision_candidates, self_collision_pairs, Controller, ControllerConfig,
    ImpedanceVariant, PairGeometry, Reference, TaskConfig,
};
use nullspace::record::EventKind;
use nullspace::scene::{run, NoSink, Scene};
use nullspace::sim::{EngineConfig, SelfProximity, SimWorld};

/// The LWR with the elbow folded and the wrist bent (a state where several pairs are near).
fn folded() -> DVector<f64> {
    DVector::from_column_slice(&[0.2, 0.3, -0.4, 2.4, 0.3, -0.9, 0.1])
}

fn world(q: &DVector<f64>) -> SimWorld {
    let cfg = EngineConfig {
        self_collision: true,
        joint_limits: false,
        ..EngineConfig::default()
    };
    let mut sim = SimWorld::new(&lwr(), &cfg).unwrap();
    sim.set_state(q, &DVector::zeros(7)).unwrap();
    sim
}

/// The soft minimum of every pair's distance at `q`.
fn soft_distances(pairs: &[(usize, usize)], q: &DVector<f64>) -> Vec<f64> {
    distances(pairs, q)
        .into_iter()
        .map(|(_, soft)| soft)
        .collect()
}

/// The exact and the soft-minimum distance of every pair at `q`.
fn distances(pairs: &[(usize, usize)], q: &DVector<f64>) -> Vec<(f64, f64)> {
    let sim = world(q);
    let mut prox = SelfProximity::new(&sim, pairs).unwrap();
    prox.update(&sim).unwrap();
    prox.pairs()
        .iter()
        .map(|p| (p.distance, p.gradient.distance))
        .collect()
}

/// A controller with the tool position, self-collision avoidance of `pairs` (names) and the
/// null-space impedance; every pair active at `activation`.
fn controller(pairs: &[(String, String)], activation: f64) -> Controller {
    let refs: Vec<(&str, &str)> = pairs
        .iter()
        .map(|(a, b)| (a.as_str(), b.as_str()))
        .collect();
    let cfg = ControllerConfig::pseudo_inverse(vec![
        TaskConfig::position("tool").kp(100.0).kd(20.0),
        TaskConfig::avoidance(&[], activation, 0.03, 100.0, 20.0).self_collision(&refs),
        TaskConfig::null_space_impedance(ImpedanceVariant::Eq32, 8.0, 4.0).md(3.0),
    ]);
    Controller::new(&lwr(), cfg).unwrap()
}

fn names(pairs: &[(usize, usize)]) -> Vec<(String, String)> {
    let model = lwr();
    pairs
        .iter()
        .map(|&(a, b)| (model.bodies[a].name.clone(), model.bodies[b].name.clone()))
        .collect()
}

/// Each link–link row is the gradient of its pair's soft-minimum distance: the difference
/// of the two links' point Jacobians (and angular terms), against central differences of
/// the engine-side distance over every joint. (Not the base's cylinder against body 7's two
/// cylinders: GJK gives that pair's points to about 1e-5 m only, `sim/proximity.rs`.)
#[test]
fn a_link_link_row_is_the_gradient_of_the_pair_distance() {
    let model = lwr();
    let pairs = self_collision_candidates(&model);
    let q = folded();
    let qd = DVector::from_column_slice(&[0.1, -0.2, 0.05, 0.3, -0.1, 0.2, 0.1]);
    let rows = |q: &DVector<f64>, qd: &DVector<f64>| {
        let sim = world(q);
        let mut prox = SelfProximity::new(&sim, &pairs).unwrap();
        prox.update(&sim).unwrap();
        let mut c = controller(&names(&pairs), 10.0);
        let ids: Vec<_> = c.self_pair_ids(1).unwrap().collect();
        for (id, p) in ids.iter().zip(prox.pairs()) {
            c.set_pair_geometry(1, *id, p.geometry()).unwrap();
        }
        c.set_reference(2, Reference::joints(q.as_slice())).unwrap();
        c.step(&model, q, qd, &DVector::zeros(7)).unwrap();
        let t = c.task(1).unwrap();
        t.j.clone()
    };
    let j = rows(&q, &qd);
    let h = 1e-6;
    let mut checked = 0;
    for k in 0..7 {
        let (mut qp, mut qm) = (q.clone(), q.clone());
        qp[k] += h;
        qm[k] -= h;
        let (dp, dm) = (soft_distances(&pairs, &qp), soft_distances(&pairs, &qm));
        for (i, pair) in pairs.iter().enumerate() {
            if *pair == (0, 7) {
                continue;
            }
            let fd = (dp[i] - dm[i]) / (2.0 * h);
            assert!(
                (fd - j[(i, k)]).abs() < 1e-5 * (1.0 + fd.abs()),
                "pair {pair:?}, joint {}: J = {}, central difference {fd}",
                k + 1,
                j[(i, k)]
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 20 * 7);
}

/// The pair distance of `SelfProximity` is the engine's geometry: two capsules of the
/// straight arm by hand, and symmetric in the order of the pair.
#[test]
fn link_link_distances_are_the_colliders() {
    let q = DVector::zeros(7);
    let sim = world(&q);
    let mut prox = SelfProximity::new(&sim, &[(1, 3), (3, 1), (2, 5)]).unwrap();
    prox.update(&sim).unwrap();
    let p = prox.pairs();
    // Straight up: link 1's segment ends at z = 0.262 m, link 3's starts at 0.562 m;
    // link 2's ends at 0.4555, link 5's starts at 0.952: radii 6.5 cm, 6.5 and 6 cm.
    assert!(
        (p[0].distance - (0.562 - 0.262 - 0.13)).abs() < 1e-9,
        "{}",
        p[0].distance
    );
    assert!((p[1].distance - p[0].distance).abs() < 1e-12);
    assert!(
        (p[2].distance - (0.952 - 0.4555 - 0.125)).abs() < 1e-9,
        "{}",
        p[2].distance
    );
    assert!(
        (p[0].normal.z + 1.0).abs() < 1e-12,
        "from link 3 down to link 1"
    );
}

/// `self_collision = true` keeps the pairs that can come within the activation distance
/// over the joint ranges; what it drops is at least that far apart at random
/// configurations within the ranges (the test is conservative: it never drops a pair that
/// can come close), and the forearm against the upper arm, 13 cm apart at the elbow's
/// stop, is dropped at 10 cm and kept at 15 cm.
#[test]
fn the_pairs_that_cannot_meet_are_dropped() {
    let model = lwr();
    let all = self_collision_candidates(&model);
    assert_eq!(all.len(), 21);
    let at = |d: f64| self_collision_pairs(&model, d);
    let (near, far) = (at(0.1), at(0.15));
    eprintln!(
        "kept at 0.10 m: {} {:?}; at 0.15 m: {} {:?}",
        near.len(),
        near,
        far.len(),
        far
    );
    assert!(!near.contains(&(2, 5)), "{near:?}");
    assert!(far.contains(&(2, 5)), "{far:?}");
    assert!(
        near.iter().all(|p| far.contains(p)),
        "monotone in the distance"
    );
    let mut rng = common::Rng(34);
    for &(a, b) in all.iter().filter(|p| !near.contains(p)) {
        for _ in 0..300 {
            let q: Vec<f64> = model
                .joints
                .iter()
                .map(|j| rng.range(j.limits.lower, j.limits.upper))
                .collect();
            let (d, _) = distances(&[(a, b)], &DVector::from_vec(q.clone()))[0];
            assert!(d >= 0.1, "({a}, {b}) dropped but {d} m at {q:?}");
        }
    }
    // The task takes them: its rows are the kept pairs.
    let cfg = ControllerConfig::pseudo_inverse(vec![
        TaskConfig::position("tool").kp(100.0).kd(20.0),
        TaskConfig::avoidance(&[], 0.1, 0.03, 100.0, 20.0).self_collision(&[]),
    ]);
    let c = Controller::new(&model, cfg).unwrap();
    assert_eq!(c.avoidance_self_pairs(1).unwrap().collect::<Vec<_>>(), near);
}

/// Link pairs by name.
type Pairs<'a> = &'a [(&'a str, &'a str)];

/// Every error of the self-collision keys is one line naming its field.
#[test]
fn bad_self_collision_input_names_the_field() {
    let model = lwr();
    let build = |pairs: &[(&str, &str)], safety: f64| {
        let cfg = ControllerConfig::pseudo_inverse(vec![
            TaskConfig::position("tool").kp(100.0).kd(20.0),
            TaskConfig::avoidance(&[], 0.1, safety, 100.0, 20.0).self_collision(pairs),
        ]);
        Controller::new(&model, cfg).err().map(|e| e.to_string())
    };
    let cases: [(Pairs, f64, &str); 6] = [
        (
            &[("link_2", "link_9")],
            0.03,
            "tasks[1].pairs[0]: \"link_9\" is not a link",
        ),
        (
            &[("link_2", "link_3")],
            0.03,
            "tasks[1].pairs[0]: \"link_2\" and \"link_3\" are adjacent",
        ),
        (
            &[("link_4", "link_4")],
            0.03,
            "tasks[1].pairs[0]: \"link_4\" and \"link_4\" are one body",
        ),
        (
            &[("link_7", "tool")],
            0.03,
            "tasks[1].pairs[0]: \"link_7\" and \"tool\" are one body",
        ),
        (
            &[("link_2", "link_5"), ("link_5", "link_2")],
            0.03,
            "tasks[1].pairs[1]: the pair",
        ),
        (
            &[("link_2", "link_5")],
            -0.01,
            "tasks[1].safety: must be finite and ≥ 0",
        ),
    ];
    for (pairs, safety, want) in cases {
        let e = build(pairs, safety).expect("an error");
        assert!(e.starts_with(want), "{e}");
        assert!(!e.contains('\n'), "{e}");
    }
    assert!(build(&[("link_2", "link_5")], 0.03).is_none());
    // Both keys at once.
    let mut both =
        TaskConfig::avoidance(&[], 0.1, 0.03, 100.0, 20.0).self_collision(&[("link_2", "link_5")]);
    if let nullspace::control::TaskKind::Avoidance { self_collision, .. } = &mut both.kind {
        *self_collision = true;
    }
    let cfg = ControllerConfig::pseudo_inverse(vec![
        TaskConfig::position("tool").kp(100.0).kd(20.0),
        both,
    ]);
    let e = Controller::new(&model, cfg).err().unwrap().to_string();
    assert!(
        e.starts_with("tasks[1].pairs: give self_collision = true"),
        "{e}"
    );
}

/// In a scene file: the same errors, with the file's name and a negative activation too.
#[test]
fn bad_self_collision_keys_in_a_scene_are_one_line_errors() {
    let cases = [
        (
            "self_collision = true       # every",
            "pairs = [[\"link_2\", \"link_9\"]] #",
            "tasks[1].pairs[0]",
        ),
        (
            "self_collision = true       # every",
            "pairs = [[\"link_1\", \"link_2\"]] #",
            "tasks[1].pairs[0]",
        ),
        ("safety = 0.03 ", "safety = -0.03 ", "tasks[1].safety"),
        (
            "activation = 0.08 ",
            "activation = -0.08 ",
            "tasks[1].activation",
        ),
    ];
    let text = std::fs::read_to_string(repo("scenes/self_collision_fold.toml")).unwrap();
    let urdf = repo("robots/lwr4.urdf").display().to_string();
    let file = common::scratch("self_avoidance_bad").join("bad.toml");
    for (from, to, field) in cases {
        assert!(text.contains(from), "{from}");
        let bad = text.replace(from, to).replace("../robots/lwr4.urdf", &urdf);
        std::fs::write(&file, bad).unwrap();
        let e = Scene::load(&file, &[])
            .err()
            .map(|e| nullspace::error_chain(&e))
            .unwrap_or_else(|| panic!("{to}: no error"));
        assert!(e.contains(field) && e.contains("bad.toml"), "{to}: {e}");
        assert!(!e.contains('\n'), "{e}");
    }
}

struct Run {
    trace: nullspace::record::Trace,
    summary: nullspace::record::Summary,
}

fn run_scene(name: &str) -> Run {
    let scene = Scene::load(&repo(&format!("scenes/{name}.toml")), &[]).unwrap();
    let out = run(&scene, None, &mut NoSink, &AtomicBool::new(false)).unwrap();
    assert!(out.stopped.is_none(), "{name}: {:?}", out.stopped);
    Run {
        trace: out.trace,
        summary: out.summary,
    }
}

/// The fold with self-collision avoidance: no link–link contact in the engine, the
/// closest pair at least the safety distance less 2 mm, the tool within 0.1 mm of where it
/// started; the twin without avoidance drives link 5 into link 2 (self-contact steps, an
/// event, the summary line).
#[test]
fn the_fold_keeps_the_links_apart() {
    let on = run_scene("self_collision_fold");
    let off = run_scene("self_collision_fold_noavoid");
    let contact = |r: &Run| r.trace.column("self_contact").expect("self_contact column");
    let steps = |r: &Run| contact(r).iter().filter(|&&c| c > 0.5).count();
    let dist = on.trace.column("dist_self").expect("dist_self column");
    let closest = dist.iter().copied().fold(f64::INFINITY, f64::min);
    let link_link = on
        .summary
        .avoidance
        .iter()
        .find(|c| c.obstacle == "link–link")
        .expect("the link–link clearance");
    eprintln!(
        "fold: closest pair {closest:.4} m (safety 0.03), tool error max {:.2e} m, \
         self-contact {} steps / {:?} s; twin: {} steps / {:?} s, peak contact events {:?}",
        on.summary.ee_err_max,
        steps(&on),
        on.summary.self_contact_time,
        steps(&off),
        off.summary.self_contact_time,
        off.trace
            .events
            .iter()
            .filter(|e| e.kind == EventKind::SelfContactStart)
            .map(|e| e.text.clone())
            .collect::<Vec<_>>()
    );
    assert_eq!(steps(&on), 0, "no link–link contact");
    assert_eq!(on.summary.self_contact_time, Some(0.0));
    assert!(closest >= 0.03 - 0.002, "closest pair {closest} m");
    assert!((link_link.min_distance - closest).abs() < 1e-12);
    assert!(
        on.summary.ee_err_max < 1e-4,
        "tool {} m",
        on.summary.ee_err_max
    );
    assert!(
        steps(&off) > 50,
        "the twin's links meet: {} steps",
        steps(&off)
    );
    assert!(off.summary.self_contact_time.unwrap() > 0.05);
    let starts: Vec<_> = off
        .trace
        .events
        .iter()
        .filter(|e| e.kind == EventKind::SelfContactStart)
        .collect();
    assert!(!starts.is_empty());
    assert!(
        starts[0].text.contains("link_2–link_5"),
        "{}",
        starts[0].text
    );
}

/// A pair handle set with non-finite geometry is refused (the other link's point too).
#[test]
fn a_non_finite_link_link_geometry_is_refused() {
    let mut c = controller(&[("link_2".into(), "link_5".into())], 0.1);
    let id = c.self_pair_ids(1).unwrap().next().unwrap();
    let mut g = PairGeometry::FAR;
    g.other_point.x = f64::NAN;
    assert!(c.set_pair_geometry(1, id, g).is_err());
    assert!(c.set_pair_geometry(1, id, PairGeometry::FAR).is_ok());
}

/// The distances of every candidate pair, their geometry into the task and the controller's
/// step allocate nothing, with every pair active.
#[test]
fn a_step_with_self_collision_avoidance_allocates_nothing() {
    let model = lwr();
    let pairs = self_collision_candidates(&model);
    let q = folded();
    let (qd, zero) = (DVector::from_element(7, 0.1), DVector::zeros(7));
    let sim = world(&q);
    let mut prox = SelfProximity::new(&sim, &pairs).unwrap();
    let mut c = controller(&names(&pairs), 10.0);
    let ids: Vec<_> = c.self_pair_ids(1).unwrap().collect();
    c.set_reference(2, Reference::joints(q.as_slice())).unwrap();
    let step = |c: &mut Controller, prox: &mut SelfProximity| {
        prox.update(&sim).unwrap();
        for (id, p) in ids.iter().zip(prox.pairs()) {
            c.set_pair_geometry(1, *id, p.geometry()).unwrap();
        }
        std::hint::black_box(c.step(&model, &q, &qd, &zero).unwrap());
    };
    step(&mut c, &mut prox);
    let count = common::alloc::allocations(|| {
        for _ in 0..3 {
            step(&mut c, &mut prox);
        }
    });
    assert_eq!(count, 0, "{count} allocations");
    let ad = c.task(1).unwrap().avoidance().unwrap();
    assert!(ad.h.iter().all(|&h| h > 0.0), "every pair active: {}", ad.h);
}

/// With a cutoff, a pair whose covers are beyond it keeps their distance, at most its exact
/// one and at least the cutoff; a pair within it is exactly as without a cutoff.
#[test]
fn a_cutoff_spares_only_pairs_beyond_it() {
    let model = lwr();
    let pairs = self_collision_candidates(&model);
    let q = folded();
    let sim = world(&q);
    let mut exact = SelfProximity::new(&sim, &pairs).unwrap();
    let mut cut = SelfProximity::new(&sim, &pairs).unwrap().with_cutoff(0.1);
    exact.update(&sim).unwrap();
    cut.update(&sim).unwrap();
    let (mut near, mut far) = (0, 0);
    for (e, c) in exact.pairs().iter().zip(cut.pairs()) {
        if c.exact {
            assert_eq!(e, c);
            near += 1;
        } else {
            assert!(
                c.distance >= 0.1 && c.distance <= e.distance + 1e-12,
                "{c:?} {e:?}"
            );
            far += 1;
        }
    }
    assert!(near > 0 && far > 0, "{near} near, {far} far");
}
