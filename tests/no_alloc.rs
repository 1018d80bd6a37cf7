//! The algorithms of one control step allocate nothing: counted by a global allocator.

mod common;

use common::alloc::allocations;
use nalgebra::{DMatrix, DVector, Vector3};
use nullspace::dynamics::*;

#[test]
fn dynamics_cycle_allocates_nothing() {
    let model = common::lwr();
    let mut data = Data::new(&model);
    let q = DVector::from_element(7, 0.3);
    let qd = DVector::from_element(7, -0.2);
    let qdd = DVector::from_element(7, 0.1);
    let mut j = DMatrix::zeros(6, 7);
    let mut x = DVector::from_element(7, 1.0);
    let mut cols = DMatrix::from_element(7, 3, 1.0);
    let tool = model.frame_point(model.tip, Vector3::zeros());
    let n = allocations(|| {
        forward_kinematics(&model, &mut data, &q);
        forward_kinematics_derivatives(&model, &mut data, &qd);
        frame_jacobian(&model, &data, model.tip, &mut j);
        let b = point_bias_acceleration(&data, &tool);
        std::hint::black_box(b);
        rnea(&model, &mut data, &q, &qd, &qdd);
        nonlinear_effects(&model, &mut data, &q, &qd);
        gravity_torque(&model, &mut data, &q);
        crba(&model, &mut data, &q);
        factor_mass_matrix(&mut data).unwrap();
        solve_mass_matrix(&data, &mut x);
        solve_mass_matrix_columns(&data, &mut cols);
        coriolis_matrix(&model, &mut data, &q, &qd);
    });
    assert_eq!(n, 0, "the dynamics cycle allocated {n} times");
}
