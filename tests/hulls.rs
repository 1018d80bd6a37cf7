//! Distance queries on convex-hull colliders: the Panda's mesh links (their convex hulls)
//! and mesh obstacle parts, against parry's exact queries on the engine's colliders
//! (`sim::collider_distance`, the oracle); a triangle-mesh link is refused in one line; no
//! allocation in an update; and scenes with a mesh part: an avoidance scene runs, its
//! `dist_<obstacle>` column the oracle's.

mod common;

use std::sync::atomic::AtomicBool;

use common::alloc::allocations;
use common::{panda, panda_ready, repo, Rng};
use nalgebra::{DVector, Isometry3, Vector3};
use nullspace::dynamics::{forward_kinematics, Data};
use nullspace::model::MeshData;
use nullspace::scene::{run, NoSink, Scene};
use nullspace::sim::{
    collider_distance, collider_triangles, EngineConfig, MeshCollision, ObstacleHandle,
    ObstacleMode, ObstaclePart, ObstacleShape, ObstacleSpec, Proximity, SelfProximity, Separation,
    SimWorld,
};

/// GJK on two polytopes ends on their closest features (rounding left, asserted at 1e-9 m).
const TOL: f64 = 1e-9;

/// A hull part: the convex hull of the Panda's `link4` collision mesh.
fn link4_hull() -> ObstacleShape {
    let stl =
        repo("robots/panda/example-robot-data/robots/panda_description/meshes/collision/link4.stl");
    let mesh = MeshData::load(&stl, &Vector3::repeat(1.0)).unwrap();
    let (vertices, triangles) = collider_triangles(&mesh, MeshCollision::ConvexHull).unwrap();
    ObstacleShape::Hull {
        vertices: vertices.into(),
        triangles: triangles.into(),
    }
}

/// An obstacle of a hull part and a box part at `pose`.
fn hull_and_box(pose: Isometry3<f64>) -> ObstacleSpec {
    ObstacleSpec::new("visitor", ObstacleMode::Virtual)
        .part(ObstaclePart::new("hull", link4_hull()))
        .part(
            ObstaclePart::cuboid("box", 0.05, 0.03, 0.02)
                .at(Isometry3::translation(0.0, 0.0, 0.15)),
        )
        .pose(pose)
}

/// The oracle: the smallest signed distance (`collider_distance`) of body `b`'s colliders to
/// obstacle `h`'s, and its points.
fn oracle(sim: &SimWorld, b: usize, h: ObstacleHandle) -> nullspace::sim::ColliderDistance {
    let mut best: Option<nullspace::sim::ColliderDistance> = None;
    for &(l, _) in sim.link_colliders().iter().filter(|(_, lb)| *lb == b) {
        for &o in sim.obstacle_colliders(h).unwrap() {
            let d = collider_distance(sim, l, o).unwrap();
            if best.is_none_or(|x| d.distance < x.distance) {
                best = Some(d);
            }
        }
    }
    best.unwrap()
}

/// The Panda's hull links against a hull part and a box part at random configurations and
/// poses: every pair's distance and closest points are parry's (the hull–hull, hull–box
/// pairs); separation's approach is their minimum; the sample reaches contact.
#[test]
fn panda_hull_links_match_parry() {
    let model = panda();
    let mut rng = Rng(41);
    let bodies: Vec<usize> = (1..=model.nv()).collect();
    let (mut checked, mut near, mut overlap) = (0, 0, 0);
    let mut data = Data::new(&model);
    for _case in 0..40 {
        let q = rng.config(&model);
        let mut sim = SimWorld::new(&model, &EngineConfig::default()).unwrap();
        sim.set_state(&q, &DVector::zeros(model.nv())).unwrap();
        let b = bodies[(rng.uniform() * bodies.len() as f64) as usize % bodies.len()];
        forward_kinematics(&model, &mut data, &q);
        let centre = data.o_p[b];
        let spec = hull_and_box(rng.pose_around(centre, (0.0, 0.25)));
        let h = sim.add_obstacle(spec).unwrap();
        let pairs: Vec<_> = bodies.iter().map(|&b| (b, h)).collect();
        let mut prox = Proximity::new(&sim, &pairs).unwrap();
        prox.update(&sim).unwrap();
        let mut sep = Separation::new(&sim, &bodies, &[h]).unwrap();
        sep.update(&sim, None).unwrap();
        let mut smallest = f64::INFINITY;
        for (p, &b) in prox.pairs().iter().zip(&bodies) {
            let want = oracle(&sim, b, h);
            smallest = smallest.min(p.distance);
            if want.distance <= 0.0 {
                // Overlapping hulls (radius 0): the distance is 0, parry's depth below it.
                assert_eq!(p.distance, 0.0, "body {b}");
                overlap += 1;
                continue;
            }
            let err = (p.distance - want.distance)
                .abs()
                .max((p.link_point - want.point_a).norm())
                .max((p.obstacle_point - want.point_b).norm());
            assert!(err < TOL, "body {b}: {p:?} against {want:?}");
            if want.distance < 0.01 {
                near += 1;
            }
            checked += 1;
        }
        let a = sep.approach()[0].distance;
        assert!(
            (a - smallest).abs() < TOL,
            "separation {a} against {smallest}"
        );
    }
    eprintln!("{checked} pairs apart ({near} within 1 cm), {overlap} overlapping");
    assert!(
        checked > 150 && near > 5 && overlap > 5,
        "{checked} {near} {overlap}"
    );
}

/// Link–link pairs of the Panda's hulls (self-collision) against parry.
#[test]
fn panda_self_pairs_match_parry() {
    let model = panda();
    let mut rng = Rng(43);
    let n = model.nv();
    let pairs: Vec<(usize, usize)> = (1..=n)
        .flat_map(|a| (a + 2..=n).map(move |b| (a, b)))
        .collect();
    let mut checked = 0;
    for _ in 0..20 {
        let q = rng.config(&model);
        let mut sim = SimWorld::new(&model, &EngineConfig::default()).unwrap();
        sim.set_state(&q, &DVector::zeros(n)).unwrap();
        let mut prox = SelfProximity::new(&sim, &pairs).unwrap();
        prox.update(&sim).unwrap();
        for (p, &(a, b)) in prox.pairs().iter().zip(&pairs) {
            let mut want: Option<nullspace::sim::ColliderDistance> = None;
            for &(ca, _) in sim.link_colliders().iter().filter(|(_, l)| *l == a) {
                for &(cb, _) in sim.link_colliders().iter().filter(|(_, l)| *l == b) {
                    let d = collider_distance(&sim, ca, cb).unwrap();
                    if want.is_none_or(|w| d.distance < w.distance) {
                        want = Some(d);
                    }
                }
            }
            let want = want.unwrap();
            if want.distance <= 0.0 {
                assert_eq!(p.distance, 0.0);
                continue;
            }
            let err = (p.distance - want.distance)
                .abs()
                .max((p.point_a - want.point_a).norm())
                .max((p.point_b - want.point_b).norm());
            assert!(err < TOL, "({a}, {b}): {p:?} against {want:?}");
            checked += 1;
        }
    }
    assert!(checked > 200, "{checked}");
}

/// The Panda's links as a convex decomposition (compounds of hulls): each part is a core.
#[test]
fn panda_decomposition_links_match_parry() {
    let model = panda();
    let config = EngineConfig {
        mesh_collision: MeshCollision::Decomposition,
        ..EngineConfig::default()
    };
    let mut sim = SimWorld::new(&model, &config).unwrap();
    sim.set_state(&panda_ready(), &DVector::zeros(model.nv()))
        .unwrap();
    let mut rng = Rng(47);
    let spec = hull_and_box(rng.pose_around(Vector3::new(0.3, 0.0, 0.5), (0.0, 0.05)));
    let h = sim.add_obstacle(spec).unwrap();
    let bodies: Vec<usize> = (1..=model.nv()).collect();
    let pairs: Vec<_> = bodies.iter().map(|&b| (b, h)).collect();
    let mut prox = Proximity::new(&sim, &pairs).unwrap();
    prox.update(&sim).unwrap();
    for (p, &b) in prox.pairs().iter().zip(&bodies) {
        let want = oracle(&sim, b, h);
        if want.distance > 0.0 {
            assert!(
                (p.distance - want.distance).abs() < TOL,
                "body {b}: {} against {}",
                p.distance,
                want.distance
            );
        }
    }
}

/// A triangle-mesh link (`mesh_collision = "trimesh"`) is refused in one line naming the
/// link, why, and what to use.
#[test]
fn a_trimesh_link_is_refused_in_one_line() {
    let model = panda();
    let config = EngineConfig {
        mesh_collision: MeshCollision::Trimesh,
        ..EngineConfig::default()
    };
    let mut sim = SimWorld::new(&model, &config).unwrap();
    let h = sim
        .add_obstacle(
            ObstacleSpec::new("ball", ObstacleMode::Virtual).part(ObstaclePart::sphere("b", 0.05)),
        )
        .unwrap();
    let e = Proximity::new(&sim, &[(1, h)]).unwrap_err().to_string();
    eprintln!("{e}");
    assert!(
        e.contains("link panda_link1") && e.contains("hollow"),
        "{e}"
    );
    assert!(e.contains("\"convex_hull\""), "{e}");
    assert_eq!(e.lines().count(), 1);
}

/// An update of hull pairs (Panda links against a hull and a box part, and link–link)
/// allocates nothing.
#[test]
fn a_hull_update_allocates_nothing() {
    let model = panda();
    let mut sim = SimWorld::new(&model, &EngineConfig::default()).unwrap();
    sim.set_state(&panda_ready(), &DVector::zeros(model.nv()))
        .unwrap();
    let h = sim
        .add_obstacle(hull_and_box(Isometry3::translation(0.35, 0.0, 0.45)))
        .unwrap();
    let bodies: Vec<usize> = (1..=model.nv()).collect();
    let pairs: Vec<_> = bodies.iter().map(|&b| (b, h)).collect();
    let mut prox = Proximity::new(&sim, &pairs).unwrap();
    let mut own = SelfProximity::new(&sim, &[(1, 5), (2, 7), (3, 6)]).unwrap();
    let mut sep = Separation::new(&sim, &bodies, &[h]).unwrap();
    prox.update(&sim).unwrap();
    let count = allocations(|| {
        for _ in 0..3 {
            prox.update(&sim).unwrap();
            own.update(&sim).unwrap();
            sep.update(&sim, None).unwrap();
        }
    });
    assert_eq!(count, 0, "{count} allocations");
    assert!(prox.pairs().iter().all(|p| p.distance.is_finite()));
}

/// `panda_press` (the Panda's hull links) with an avoidance task, its forearm a mesh part
/// (the hull of `link4.stl`) and a virtual obstacle (on its path, not a body coupled to it:
/// its pose is known), written to a scratch file named `tag`, with `edit` applied.
fn hull_scene(tag: &str, edit: impl Fn(String) -> String) -> std::path::PathBuf {
    let text = std::fs::read_to_string(repo("scenes/panda_press.toml")).unwrap();
    let stl =
        repo("robots/panda/example-robot-data/robots/panda_description/meshes/collision/link4.stl");
    let avoidance = "[[tasks]]\nname = \"avoidance\"\nkind = \"avoidance\"\nactivation = 0.15\nsafety = 0.05\nkp = 100.0\nkd = 20.0\n\n[[tasks]]\nname = \"null-space impedance\"";
    let text = text
        .replace("duration = 12.0", "duration = 5.5")
        .replace("model = \"engine\"", "model = \"none\"")
        .replacen("[[tasks]]\nname = \"null-space impedance\"", avoidance, 1)
        .replace(
            "body = \"forearm\"",
            &format!(
                "mass = 1.0\nparts = [{{ name = \"hull\", shape = \"mesh\", file = {:?} }}]",
                stl.to_str().unwrap()
            ),
        );
    assert!(text.contains("kind = \"avoidance\"") && text.contains("shape = \"mesh\""));
    let path = common::scratch("hulls").join(format!("{tag}.toml"));
    let text = text.replace("../robots/", &format!("{}/", repo("robots").display()));
    std::fs::write(&path, edit(text)).unwrap();
    path
}

/// The hull scene ([`hull_scene`]) loads and runs (before: a setup error), the avoidance
/// engages, and its `dist_forearm` column is the oracle's where the forearm holds still.
#[test]
fn an_avoidance_scene_with_a_mesh_part_runs() {
    let scratch = hull_scene("hull_avoidance", |t| t);
    let scene = Scene::load(&scratch, &[]).unwrap();
    let out = run(&scene, None, &mut NoSink, &AtomicBool::new(false)).unwrap();
    assert!(out.stopped.is_none(), "{:?}", out.stopped);
    let t = &out.trace;
    let col = |name: &str| t.columns().iter().position(|c| c == name).unwrap();
    let (tc, dc) = (col("t"), col("dist_forearm"));
    let n = scene.model.nv();
    let q0 = col("q1");
    let mut compared = 0;
    let mut min = f64::INFINITY;
    for i in 0..t.len() {
        let row = t.row(i);
        min = min.min(row[dc]);
        // The forearm holds at its last keyframe from t = 4.5 s.
        if row[tc] < 4.6 || i % 200 != 0 {
            continue;
        }
        let want_at = |j: usize| {
            let q = DVector::from_iterator(n, t.row(j)[q0..q0 + n].iter().copied());
            let mut sim = SimWorld::new(&scene.model, &EngineConfig::default()).unwrap();
            sim.set_state(&q, &DVector::zeros(n)).unwrap();
            let (pose, _) = scene.paths[0].at(row[tc]);
            let h = sim
                .add_obstacle(scene.obstacles[0].clone().pose(pose))
                .unwrap();
            (1..=n)
                .map(|b| oracle(&sim, b, h).distance)
                .fold(f64::INFINITY, f64::min)
        };
        let want = want_at(i);
        eprintln!(
            "t {}: dist_forearm {} against parry {want}",
            row[tc], row[dc]
        );
        assert!(
            (row[dc] - want).abs() < 1e-9,
            "t {}: {} against {want}",
            row[tc],
            row[dc]
        );
        compared += 1;
    }
    eprintln!("closest approach {min} m");
    assert!(compared >= 3, "{compared}");
    // The task acted on hull pairs: some pair active (between the distances: partly).
    let active = t
        .columns()
        .iter()
        .enumerate()
        .filter(|(_, c)| c.starts_with("act_"))
        .any(|(k, _)| (0..t.len()).any(|i| t.row(i)[k] > 0.0));
    assert!(
        active && min < 0.15,
        "the avoidance engaged: closest {min} m"
    );
}

/// The same scene with `mesh_collision = "trimesh"`: one line naming the link, why and what
/// to use.
#[test]
fn a_trimesh_scene_is_refused_in_one_line() {
    let path = hull_scene("hull_trimesh", |t| {
        t.replace(
            "mesh_collision = \"convex_hull\"",
            "mesh_collision = \"trimesh\"",
        )
    });
    let e = Scene::load(&path, &[])
        .map_err(|e| e.to_string())
        .and_then(|scene| {
            run(&scene, None, &mut NoSink, &AtomicBool::new(false))
                .map(|_| ())
                .map_err(|e| e.to_string())
        })
        .unwrap_err();
    eprintln!("{e}");
    assert!(e.contains("link panda_link") && e.contains("hollow"), "{e}");
    assert!(e.contains("mesh_collision = \"convex_hull\""), "{e}");
    assert_eq!(e.trim().lines().count(), 1, "{e}");
}
