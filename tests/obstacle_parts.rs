//! Obstacles of the user's own parts and the body-region presets (issue 33): the inertia of
//! parts against closed forms, the engine body's mass and inertia, a preset written as parts
//! presses alike, a soft sphere part presses with `k δ`, the summary names the region
//! touched, and bad part input is a one-line error naming the file and field.

mod common;

use std::sync::atomic::AtomicBool;

use common::press::{across_link4, held_step, link4_top, lwr_world, q_horizontal};
use nalgebra::{DVector, Isometry3, Matrix3, Vector3};
use nullspace::record::summary_table;
use nullspace::scene::{run, NoSink, Scene};
use nullspace::sim::*;
use rapier3d_f64::parry::query;

/// Mass, centre of mass and inertia about it of `spec`.
fn props(spec: &ObstacleSpec) -> (f64, Vector3<f64>, Matrix3<f64>) {
    mass_com_inertia(&spec.mass_properties())
}

fn close(a: &Matrix3<f64>, b: &Matrix3<f64>, tol: f64) -> bool {
    (a - b).abs().max() <= tol * b.abs().max()
}

/// A box, a capsule and two spheres offset by ±d (the parallel-axis theorem) at a given
/// mass: parry's combined inertia equals the closed forms.
#[test]
fn inertia_of_parts_matches_closed_forms() {
    let free = ObstacleMode::Free;
    let (a, b, c, m) = (0.1, 0.2, 0.3, 2.0);
    let cuboid = ObstacleSpec::new("box", free)
        .part(ObstaclePart::cuboid("b", a / 2.0, b / 2.0, c / 2.0))
        .mass(m);
    let i_box = Matrix3::from_diagonal(&Vector3::new(b * b + c * c, a * a + c * c, a * a + b * b))
        * (m / 12.0);
    let (mb, _, ib) = props(&cuboid);
    assert!(
        (mb - m).abs() < 1e-12 && close(&ib, &i_box, 1e-12),
        "{ib} vs {i_box}"
    );

    // Capsule: a cylinder of length l and two half balls of radius r.
    let (r, l, rho) = (0.04, 0.22, 1000.0);
    let capsule = ObstacleSpec::new("capsule", free)
        .part(ObstaclePart::capsule("c", r, l / 2.0))
        .density(rho);
    let pi = std::f64::consts::PI;
    let (mc, mh) = (rho * pi * r * r * l, rho * 2.0 / 3.0 * pi * r.powi(3));
    let izz = mc * r * r / 2.0 + 2.0 * (2.0 / 5.0) * mh * r * r;
    let ixx = mc * (l * l / 12.0 + r * r / 4.0)
        + 2.0 * mh * (2.0 * r * r / 5.0 + l * l / 4.0 + 3.0 * l * r / 8.0);
    let (m_cap, _, i_cap) = props(&capsule);
    assert!((m_cap - (mc + 2.0 * mh)).abs() < 1e-12 * m_cap);
    let want = Matrix3::from_diagonal(&Vector3::new(ixx, ixx, izz));
    assert!(close(&i_cap, &want, 1e-8), "{i_cap} vs {want}");

    // Two balls of mass m/2 at x = ±d: I_xx = 2·(2/5)(m/2) r², I_yy = I_zz = that + m d².
    let (r, d) = (0.05, 0.2);
    let ball =
        |x: f64| ObstaclePart::sphere(format!("s{x}"), r).at(Isometry3::translation(x, 0.0, 0.0));
    let pair = ObstacleSpec::new("pair", free)
        .part(ball(d))
        .part(ball(-d))
        .mass(m);
    let own = 2.0 / 5.0 * m * r * r;
    let want = Matrix3::from_diagonal(&Vector3::new(own, own + m * d * d, own + m * d * d));
    let (mp, com, ip) = props(&pair);
    assert!((mp - m).abs() < 1e-12 && com.norm() < 1e-12);
    assert!(close(&ip, &want, 1e-12), "{ip} vs {want}");
}

/// The engine's body of a parts obstacle has the mass the scene asked and the inertia of
/// its shapes (a box and an offset ball, 3 kg).
#[test]
fn engine_body_has_the_asked_mass_and_inertia() {
    let q0 = q_horizontal();
    let (_, mut sim, _) = lwr_world(&EngineConfig::default(), &q0);
    let spec = ObstacleSpec::new("table", ObstacleMode::Free)
        .part(ObstaclePart::cuboid("top", 0.3, 0.2, 0.02))
        .part(ObstaclePart::sphere("knob", 0.05).at(Isometry3::translation(0.2, 0.1, 0.1)))
        .mass(3.0)
        .pose(Isometry3::translation(2.0, 0.0, 0.0));
    let (m, com, inertia) = props(&spec);
    let h = sim.add_obstacle(spec).unwrap();
    assert!((sim.obstacle_mass(h).unwrap() - 3.0).abs() < 1e-12 && (m - 3.0).abs() < 1e-12);
    let body = &sim.physics().bodies[sim.obstacle_body(h).unwrap()];
    let local = body.mass_properties().local_mprops;
    let (me, come, ie) = mass_com_inertia(&local);
    assert!((me - 3.0).abs() < 1e-12);
    assert!((come - com).norm() < 1e-12, "{come} vs {com}");
    assert!(close(&ie, &inertia, 1e-9), "{ie} vs {inertia}");
}

/// A scene file with `text`'s obstacle body replaced by `body` (TOML lines), its URDF
/// absolute, written to a scratch folder; the scene loaded or the error's text.
fn scene_with(tag: &str, text: &str, body: &str) -> Result<Scene, String> {
    let urdf = common::repo("robots/lwr4.urdf");
    let text = text
        .replace("../robots/lwr4.urdf", urdf.to_str().unwrap())
        .replace("body = \"forearm_and_hand\"", body);
    let path = common::scratch("obstacle_parts").join(format!("{tag}.toml"));
    std::fs::write(&path, text).unwrap();
    Scene::load(&path, &[]).map_err(|e| e.to_string())
}

fn soft_scene() -> String {
    std::fs::read_to_string(common::repo("scenes/case2_engine_msr_soft.toml")).unwrap()
}

/// `forearm_and_hand` written as parts (same shapes, the preset's mass) gives the preset's
/// spec, and pressed on link 4 the same contact force.
#[test]
fn preset_as_parts_presses_alike() {
    let mode = ObstacleMode::Coupled(Coupling::default());
    let preset = ObstacleSpec::forearm_and_hand(Isometry3::identity(), mode);
    let mass = preset.mass_properties().mass();
    let body = format!(
        "mass = {mass:?}\nparts = [\n\
         {{ name = \"forearm\", shape = \"capsule\", radius = 0.04, length = 0.22, position = [0.0, 0.0, -0.15], region = \"forearm\" }},\n\
         {{ name = \"hand\", shape = \"box\", size = [0.09, 0.025, 0.09], position = [0.0, 0.0, 0.045], region = \"hand\" }},\n]"
    );
    let scene = scene_with("as_parts", &soft_scene(), &body).unwrap();
    let parts = &scene.obstacles[0];
    assert_eq!(parts.parts, preset.parts);
    assert!(
        (parts.density - preset.density).abs() < 1e-9,
        "{}",
        parts.density
    );
    let press = |spec: ObstacleSpec| {
        let q0 = q_horizontal();
        let (model, mut sim, mut data) = lwr_world(&EngineConfig::default(), &q0);
        let top = link4_top(&model, &mut data, &q0);
        let spec = spec.compliance(Compliance::new(40_000.0, 200.0));
        let o = sim
            .add_obstacle(spec.pose(across_link4(&top, 0.0, 0.0)))
            .unwrap();
        let (mut q, mut qd) = (q0.clone(), DVector::zeros(7));
        for i in 0..1500 {
            let dz = (i as f64 / 1000.0).min(1.0) * 0.01;
            sim.set_obstacle_driver(o, &across_link4(&top, 0.0, dz))
                .unwrap();
            held_step(&mut sim, (&model, &mut data), &q0, &mut q, &mut qd);
        }
        sim.total_contact_force()
    };
    let (f_preset, f_parts) = (press(preset), press(parts.clone()));
    eprintln!("preset {f_preset}, parts {f_parts}");
    assert!(f_preset.norm() > 5.0);
    assert!((f_preset - f_parts).norm() < 1e-6 * f_preset.norm());
}

/// A soft sphere part (radius 4 cm, 1 kg) pressed 1 cm into link 4 by its coupling: at rest
/// the force is `k δ`, `δ` the penetration of the sphere into the link's capsule.
#[test]
fn soft_sphere_part_presses_k_delta() {
    let k = 25_000.0;
    let q0 = q_horizontal();
    let (model, mut sim, mut data) = lwr_world(&EngineConfig::default(), &q0);
    let top = link4_top(&model, &mut data, &q0);
    let spec = ObstacleSpec::new("ball", ObstacleMode::Coupled(Coupling::default()))
        .part(ObstaclePart::sphere("ball", 0.04).at(Isometry3::translation(0.0, 0.0, -0.15)))
        .mass(1.0)
        .compliance(Compliance::new(k, 2.0 * k.sqrt()))
        .pose(across_link4(&top, 0.0, 0.0));
    let o = sim.add_obstacle(spec).unwrap();
    let (mut q, mut qd) = (q0.clone(), DVector::zeros(7));
    for i in 0..2500 {
        let dz = (i as f64 / 1000.0).min(1.0) * 0.01;
        sim.set_obstacle_driver(o, &across_link4(&top, 0.0, dz))
            .unwrap();
        held_step(&mut sim, (&model, &mut data), &q0, &mut q, &mut qd);
    }
    // The deepest penetration of the sphere into a link, by parry's contact query.
    let world = sim.physics();
    let ball = &world.colliders[sim.obstacle_colliders(o).unwrap()[0]];
    let delta = (sim.link_colliders().iter())
        .filter_map(|(h, _)| {
            let c = &world.colliders[*h];
            query::contact(c.position(), c.shape(), ball.position(), ball.shape(), 0.0).ok()?
        })
        .map(|k| -k.dist)
        .fold(0.0, f64::max);
    let f = sim.total_contact_force();
    eprintln!("force {f}, k δ {:.3} N (δ {delta:.3e} m)", k * delta);
    assert!(f.z < -5.0, "no press: {f}");
    assert!((f.norm() - k * delta).abs() < 0.02 * f.norm(), "F ≠ k δ");
}

/// `scenes/hand_press.toml`: the hand preset pressing on link 4; the summary names the
/// region touched with its ISO/TS 15066 limit.
#[test]
fn summary_names_the_region_touched() {
    let s = Scene::load(&common::repo("scenes/hand_press.toml"), &[]).unwrap();
    let out = run(&s, Some(13.0), &mut NoSink, &AtomicBool::new(false)).unwrap();
    assert!(out.stopped.is_none(), "{:?}", out.stopped);
    let region = out
        .summary
        .safety
        .iter()
        .find(|f| f.region.is_some())
        .unwrap();
    assert_eq!(region.name, "hand/hand");
    assert!(region.peak_force > 1.0, "no contact: {}", region.peak_force);
    assert!((region.peak_force - out.summary.safety[0].peak_force).abs() < 1e-9);
    let table = summary_table(std::slice::from_ref(&out.summary));
    eprintln!("{table}");
    assert!(table.contains("hand/hand: ISO/TS 15066"), "{table}");
    assert!(table.contains("of 140 N allowed"), "{table}");
}

/// A mesh part is the convex hull of its file: a 0.1 × 0.2 × 0.3 m box's inertia.
#[test]
fn mesh_part_is_its_convex_hull() {
    let stl = common::repo("tests/fixtures/meshes/box_binary.stl");
    let body = format!(
        "mass = 2.0\nparts = [{{ shape = \"mesh\", file = {:?}, region = \"chest\" }}]",
        stl.to_str().unwrap()
    );
    let scene = scene_with("mesh", &soft_scene(), &body).unwrap();
    let spec = &scene.obstacles[0];
    assert!(matches!(spec.parts[0].shape, ObstacleShape::Hull { .. }));
    let (m, _, inertia) = props(spec);
    let (a, b, c) = (0.1, 0.2, 0.3);
    let want = Matrix3::from_diagonal(&Vector3::new(b * b + c * c, a * a + c * c, a * a + b * b))
        * (2.0 / 12.0);
    assert!(
        (m - 2.0).abs() < 1e-12 && close(&inertia, &want, 1e-5),
        "{inertia}"
    );
    let text = nullspace::scene::inspect(&scene).unwrap();
    assert!(
        text.contains("forearm/part0: convex hull of a mesh"),
        "{text}"
    );
    assert!(text.contains("region chest"), "{text}");
}

/// Bad part input: one line naming the scene file and the field, no panic.
#[test]
fn bad_part_input_is_a_one_line_error() {
    let part = |p: &str| format!("mass = 1.0\nparts = [{{ {p} }}]");
    let cases = [
        (part("shape = \"cone\", radius = 0.1"), "parts[0].shape"),
        (part("shape = \"sphere\""), "parts[0].radius"),
        (part("shape = \"capsule\", radius = 0.1"), "parts[0].length"),
        (
            part("shape = \"box\", size = [0.1, -0.2, 0.1]"),
            "parts[0].size",
        ),
        (
            part("shape = \"sphere\", radius = 0.1, size = [1.0, 1.0, 1.0]"),
            "parts[0].size",
        ),
        (
            part("shape = \"sphere\", radius = 0.1, region = \"knee\""),
            "parts[0].region",
        ),
        (
            part("shape = \"mesh\", file = \"no_such.stl\""),
            "parts[0].file",
        ),
        (
            "parts = [{ shape = \"sphere\", radius = 0.1 }]".to_string(),
            "obstacles[0].mass",
        ),
        (
            "mass = -1.0\nparts = [{ shape = \"sphere\", radius = 0.1 }]".into(),
            "obstacles[0].mass",
        ),
        ("body = \"knee\"".to_string(), "obstacles[0].body"),
        (String::new(), "obstacles[0].body"),
    ];
    for (k, (body, field)) in cases.iter().enumerate() {
        let e = scene_with(&format!("bad{k}"), &soft_scene(), body)
            .err()
            .unwrap_or_else(|| panic!("{body} accepted"));
        eprintln!("{e}");
        assert!(
            e.contains(&format!("bad{k}.toml")) && e.contains(field),
            "{body}: {e}"
        );
        assert_eq!(e.trim().lines().count(), 1, "{e}");
    }
    let e = scene_with(
        "bad_region",
        &soft_scene(),
        &part("shape = \"sphere\", radius = 0.1, region = \"knee\""),
    )
    .unwrap_err();
    assert!(e.contains("hand, forearm, upper_arm, chest, head"), "{e}");
    let e = scene_with(
        "bad_mesh",
        &soft_scene(),
        &part("shape = \"mesh\", file = \"no_such.stl\""),
    )
    .unwrap_err();
    assert!(e.contains("no_such.stl"), "{e}");
}
