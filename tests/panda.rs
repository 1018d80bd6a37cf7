//! The Franka Panda from its own description (`robots/panda/`, example-robot-data 6.0.0):
//! the press scene makes contact on the elbow's hulls and the tool holds (issue 17).

mod common;

use nullspace::scene::{NoSink, Runner, Scene};

/// `panda_press.toml`: the forearm comes down on the elbow; the engine resolves the contact
/// on the convex hulls of links 3 and 4 (bodies 3, 4) as one contact (no release after the
/// first touch longer than one step, no second impact), and the position task (Eq. 32 with
/// τ_msr) keeps the tool within 1e-4 m of where it started.
///
/// One step without contact 2 ms after the touch is the edge the scene sits on: the
/// impact's impulse leaves the elbow separating for one step in some runs and not in
/// others, with inputs that differ by 1e-15 (3 of 12 perturbations of `q0` by 5e-15 to
/// 3e-12 rad show it; docs/engine.md "Contact at first touch"); the contact before the fix
/// of `contact_recycle_distance` let go for 10 ms and struck again at 20.7 N.
#[test]
fn panda_press_contacts_the_elbow_and_the_tool_holds() {
    let scene = Scene::load(&common::repo("scenes/panda_press.toml"), &[]).unwrap();
    let mut runner = Runner::new(&scene, None).unwrap();
    let mut bodies = [0usize; 8];
    // Each start of contact with the steps without contact before it and the force of its
    // first step: one contact, no touch–release–touch at the first touch (`[engine]
    // contact_recycle_distance`, docs/engine.md).
    let (mut starts, mut in_contact, mut gap) = (Vec::new(), 0usize, 0usize);
    while !runner.is_done() {
        runner.step(&mut NoSink).unwrap();
        let contacts = runner.sim().contacts();
        for c in contacts {
            bodies[c.body] += 1;
        }
        if contacts.is_empty() {
            gap += 1;
            continue;
        }
        if gap > 0 {
            let force: f64 = contacts.iter().map(|c| c.force.norm()).sum();
            starts.push((runner.time(), gap, force));
        }
        (gap, in_contact) = (0, in_contact + 1);
    }
    eprintln!(
        "panda_press: contact (start s, steps before, N) {starts:?}, {in_contact} steps in contact"
    );
    let again = &starts[1..];
    assert!(
        again.iter().all(|&(_, gap, force)| gap <= 1 && force < 5.0),
        "one contact, no release, no second impact: {starts:?}"
    );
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

/// The recording shows the real Panda and what collides: its visual meshes (the DAE files,
/// resolved through the scene's package directory), the engine's convex hull of every
/// link's collision mesh under `world/robot/collision_hulls/<link>/0` attached to its body
/// frame, and a 3-D view that leaves the hulls out; the model's warnings are events.
#[test]
fn the_panda_recording_has_its_meshes_and_hulls() {
    let out_dir = std::env::temp_dir().join(format!("nullspace_panda_rec_{}", std::process::id()));
    std::fs::create_dir_all(&out_dir).unwrap();
    let rrd = out_dir.join("panda.rrd");
    common::scene_ok(&[
        "run",
        "scenes/panda_press.toml",
        "--duration",
        "0.05",
        "--save",
        rrd.to_str().unwrap(),
    ]);
    let chunks = common::rrd::chunks(&rrd);
    let has = |path: &str, component: &str| {
        chunks.iter().any(|(bp, c)| {
            !bp && c.entity_path().to_string() == path
                && c.components_identifiers()
                    .any(|i| i.to_string().starts_with(component))
        })
    };
    for link in 0..8 {
        let hull = format!("/world/robot/collision_hulls/panda_link{link}/0");
        assert!(has(&hull, "Mesh3D:"), "{hull}");
        assert!(has(&hull, "CoordinateFrame:"), "{hull}");
    }
    let visuals = chunks.iter().filter(|(bp, c)| {
        !bp && c.entity_path().to_string().contains("visual_geometries")
            && c.components_identifiers().any(|i| {
                let i = i.to_string();
                i.starts_with("Asset3D:") || i.starts_with("Mesh3D:")
            })
    });
    assert!(
        visuals.count() >= 8,
        "the links' visual meshes are in the recording"
    );
    let views = common::rrd::blueprint_views(&rrd);
    let (_, world) = views.iter().find(|(n, _)| n == "3-D").expect("3-D view");
    assert!(
        world
            .iter()
            .any(|q| q == "- /world/robot/collision_hulls/**"),
        "{world:?}"
    );
    let events: Vec<String> = chunks
        .iter()
        .filter(|(bp, c)| !bp && c.entity_path().to_string() == "/events")
        .flat_map(|(_, c)| common::rrd::chunk_strings(c, "TextLog:text"))
        .collect();
    assert!(
        events
            .iter()
            .any(|e| e.contains("model: joint 'panda_finger_joint1'")),
        "{events:?}"
    );
    std::fs::remove_dir_all(&out_dir).ok();
}

/// `self_collision = true` on the Panda: adjacent links never collide (their joints disable
/// contacts; at the ready pose neighbouring hulls touch at the joints), so gravity
/// compensation still holds it still, as with the default (off). That non-adjacent links
/// do collide when they meet is not tested here.
#[test]
fn self_collision_leaves_adjacent_links_apart() {
    use nalgebra::DVector;
    use nullspace::dynamics::{gravity_torque, Data};
    use nullspace::sim::{EngineConfig, SimWorld};
    let model = common::panda();
    let q0 = common::panda_ready();
    for self_collision in [false, true] {
        let cfg = EngineConfig {
            self_collision,
            ..EngineConfig::default()
        };
        let mut sim = SimWorld::new(&model, &cfg).unwrap();
        sim.set_state(&q0, &DVector::zeros(7)).unwrap();
        let mut data = Data::new(&model);
        let (mut q, mut qd) = (q0.clone(), DVector::zeros(7));
        for _ in 0..500 {
            gravity_torque(&model, &mut data, &q);
            sim.apply_joint_torques(&data.g).unwrap();
            sim.step().unwrap();
            sim.read_state(&mut q, &mut qd).unwrap();
        }
        let drift = (&q - &q0).amax();
        eprintln!("self_collision = {self_collision}: drift over 0.5 s {drift:.1e} rad");
        assert!(drift < 1e-8, "self_collision = {self_collision}: {drift:e}");
    }
}
