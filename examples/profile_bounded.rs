//! One bounded controller step, repeated: the Case I controller of the benches with every
//! bound of `[controller.limits]` (`LimitsConfig::all()`), at the binding state of
//! `controller/case1_step_limits_binding` (two joints at a bound, the orientation task
//! given up). For instruction counts, which a loaded machine does not blur:
//!
//! ```text
//! cargo build --release --example profile_bounded
//! valgrind --tool=callgrind target/release/examples/profile_bounded 2000
//! ```
//!
//! (`callgrind_annotate --inclusive=yes callgrind.out.*` then shows
//! `Controller::step` over the 2000 steps; docs/limits.md § 6 has the figures.)

use std::hint::black_box;

use nalgebra::{DVector, Matrix3, UnitQuaternion, Vector3};
use nullspace::control::*;

#[allow(dead_code)]
#[path = "../benches/common/cases.rs"]
mod cases;

/// The binding state the bench prints (q, q̇).
const Q: [f64; 7] = [
    -0.6166586758685288,
    -2.039131134629008,
    2.1345873847168795,
    2.0389249435639343,
    1.5830101907634235,
    1.9858872553079308,
    -2.8949428701474544,
];
const QD: [f64; 7] = [
    -0.022361161770956758,
    -0.9063125829110209,
    0.0814577053284757,
    0.5985517249639698,
    -0.6238762772025507,
    0.14286617835226087,
    -0.15156627963507274,
];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let steps: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(10_000);
    let model = cases::lwr();
    let limits = LimitsConfig::all();
    let mut c = Controller::with_limits(&model, cases::case1(), &limits, cases::PERIOD)?;
    let (p, v) = (Vector3::new(0.0, -0.39, 0.61), Vector3::new(0.01, 0.0, 0.0));
    let a = Vector3::zeros();
    c.set_reference(0, Reference::Position { p, v, a })?;
    let r = Matrix3::new(-0.866, -0.5, 0.0, 0.5, -0.866, 0.0, 0.0, 0.0, 1.0);
    c.set_reference(1, Reference::orientation(UnitQuaternion::from_matrix(&r)))?;
    c.set_reference(2, Reference::joints(&[0.4]))?;
    let (q, qd) = (DVector::from_row_slice(&Q), DVector::from_row_slice(&QD));
    let tau_msr = DVector::from_element(7, 0.3);
    let mut sum = 0.0;
    for _ in 0..steps {
        sum += c.step(&model, black_box(&q), black_box(&qd), &tau_msr)?.tau[0];
    }
    let report = c.limit_report().ok_or("no limit report")?;
    println!(
        "{steps} steps, τ₁ sum {sum:.6}, scales {:?}, {} joints at a bound",
        report.scales, report.active
    );
    Ok(())
}
