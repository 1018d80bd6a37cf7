//! The Franka Panda from its own description (`robots/panda/`, example-robot-data 6.0.0):
//! the press scene makes contact on the elbow's hulls and the tool holds (issue 17).

mod common;

use nullspace::scene::{NoSink, Runner, Scene};

/// `panda_press.toml`: the forearm comes down on the elbow; the engine resolves the contact
/// on the convex hulls of links 3 and 4 (bodies 3, 4), and the position task (Eq. 32 with
/// τ_msr) keeps the tool within 1e-4 m of where it started.
#[test]
fn panda_press_contacts_the_elbow_and_the_tool_holds() {
    let scene = Scene::load(&common::repo("scenes/panda_press.toml"), &[]).unwrap();
    let mut runner = Runner::new(&scene, None).unwrap();
    let mut bodies = [0usize; 8];
    while !runner.is_done() {
        runner.step(&mut NoSink).unwrap();
        for c in runner.sim().contacts() {
            bodies[c.body] += 1;
        }
    }
    let out = runner.finish(None, &mut NoSink);
    let s = &out.summary;
    eprintln!(
        "panda_press: contact steps per body {bodies:?}, contact {:.3} s, peak {:.1} N, tool error max {:.2e} m",
        s.contact_time, s.contact_peak, s.ee_err_max
    );
    assert!(s.contact_time > 2.0, "contact {} s", s.contact_time);
    assert!(s.contact_peak > 5.0, "peak force {} N", s.contact_peak);
    assert!(bodies[3] + bodies[4] > 0, "contact on link 3/4: {bodies:?}");
    let elsewhere: usize = bodies
        .iter()
        .enumerate()
        .filter(|(b, _)| *b != 3 && *b != 4)
        .map(|(_, c)| c)
        .sum();
    assert_eq!(elsewhere, 0, "contact only on the elbow: {bodies:?}");
    assert!(s.ee_err_max < 1e-4, "tool error {} m", s.ee_err_max);
    assert!(out.stopped.is_none());
    let line = s.joint_dynamics.as_deref();
    assert_eq!(line, Some("1–7: damping 0.003"));
}
