//! The per-step methods of `SimWorld` allocate nothing (Rapier's own step does: counted and
//! printed, not asserted).

mod common;

use common::alloc::allocations;
use nalgebra::{DVector, Isometry3, Vector3};
use nullspace::model::LinkPoint;
use nullspace::sim::*;

#[test]
fn per_step_methods_allocate_nothing() {
    let model = common::lwr();
    let mut sim = SimWorld::new(&model, &EngineConfig::default()).unwrap();
    let q = DVector::from_element(7, 0.3);
    let qd = DVector::from_element(7, -0.2);
    let tau = DVector::from_element(7, 1.0);
    let (mut q1, mut qd1, mut tau_ext) = (DVector::zeros(7), DVector::zeros(7), DVector::zeros(7));
    let o = sim
        .add_obstacle(
            ObstacleSpec::new("ball", ObstacleMode::Virtual)
                .part(ObstaclePart::sphere("ball", 0.1))
                .pose(Isometry3::translation(0.5, 0.0, 0.5)),
        )
        .unwrap();
    sim.set_ideal_contact(Some(IdealContact {
        obstacle: o,
        point: LinkPoint {
            body: 4,
            offset: Vector3::zeros(),
        },
        stiffness: 1000.0,
    }))
    .unwrap();
    sim.set_state(&q, &qd).unwrap();
    for _ in 0..3 {
        sim.step().unwrap();
    }
    let driver = Isometry3::translation(0.5, 0.0, 0.45);
    let n = allocations(|| {
        sim.set_state(&q, &qd).unwrap();
        sim.read_state(&mut q1, &mut qd1).unwrap();
        sim.apply_joint_torques(&tau).unwrap();
        sim.add_link_force(4, &Vector3::new(0.1, 0.0, 0.5), &Vector3::x())
            .unwrap();
        sim.set_obstacle_driver(o, &driver).unwrap();
        std::hint::black_box(sim.obstacle_pose(o).unwrap());
        std::hint::black_box(sim.obstacle_coupling(o).unwrap());
        std::hint::black_box(sim.link_pose(7).unwrap());
        std::hint::black_box(sim.contacts().len());
        std::hint::black_box(sim.total_contact_force());
        sim.contact_joint_torque(&mut tau_ext).unwrap();
        sim.ideal_joint_torque(&mut tau_ext).unwrap();
        std::hint::black_box(sim.ideal_contact());
    });
    assert_eq!(n, 0, "the per-step methods allocated {n} times");
    let in_step = allocations(|| sim.step().unwrap());
    eprintln!("one Rapier step allocated {in_step} times");
}
