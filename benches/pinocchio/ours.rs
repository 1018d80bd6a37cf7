//! Our side of `scripts/bench_vs_pinocchio.sh`, the twin of `harness.cpp`: times RNEA,
//! CRBA and the full dynamics cycle on one URDF, batch by batch, printing
//! `<kernel> <nanoseconds of thread CPU time per call>` per batch and `check <kernel> <values...>` lines for
//! the script's cross-check against Pinocchio (same inputs, same layout).
//!
//! Usage (the script builds and runs it):
//! `cargo bench --bench vs_pinocchio -- URDF TOOL_FRAME CALLS_PER_BATCH BATCHES [KERNEL]`
//! (with `KERNEL` = `rnea`, `crba`, `cycle` or `cycle_world_rates`, only that kernel is
//! timed: for callgrind).
//!
//! Our CRBA is timed filling **both** triangles of `M` (Pinocchio's fills the upper one).

use nalgebra::{DMatrix, DVector, Vector3};
use nullspace::dynamics::*;
use nullspace::model::RobotModel;
use std::hint::black_box;

/// The shared inputs: `q_k = 0.3 + 0.7 sin(1.3 k)`, `q̇_k = 0.5 cos(0.9 k)`,
/// `q̈_k = sin(2.1 k + 0.4)`.
fn inputs(n: usize) -> [DVector<f64>; 3] {
    let k = |k: usize| k as f64;
    [
        DVector::from_fn(n, |i, _| 0.3 + 0.7 * (1.3 * k(i)).sin()),
        DVector::from_fn(n, |i, _| 0.5 * (0.9 * k(i)).cos()),
        DVector::from_fn(n, |i, _| (2.1 * k(i) + 0.4).sin()),
    ]
}

#[path = "../common/clock.rs"]
mod clock;
use clock::thread_ns;

/// Nanoseconds of thread CPU time per call of `f` over `calls` calls.
fn batch(calls: u64, mut f: impl FnMut()) -> f64 {
    let t0 = thread_ns();
    for _ in 0..calls {
        f();
    }
    (thread_ns() - t0) / calls as f64
}

fn print_check(name: &str, x: impl IntoIterator<Item = f64>) {
    let values: Vec<String> = x.into_iter().map(|v| format!("{v:e}")).collect();
    println!("check {name} {}", values.join(" "));
}

/// The full cycle of issue 22: FK at `q` (placements, frames), the tool Jacobian, CRBA,
/// nonlinear effects — whose forward pass computes every body's velocity and acceleration at
/// `q̈ = 0` (body frames, as Pinocchio's `forwardKinematics(q, v, 0)` stores them) — and the
/// tool's `J̇ q̇` from that pass ([`point_bias_acceleration_from_nle`]).
///
/// `run_world_rates` is the same with the world-frame rates of every body
/// ([`forward_kinematics_derivatives`], what our controller runs: its tasks read the
/// velocities of several bodies) and `J̇ q̇` from them: kernel `cycle_world_rates`.
struct Cycle {
    model: RobotModel,
    data: Data,
    j: DMatrix<f64>,
    acc: nalgebra::Vector6<f64>,
}

impl Cycle {
    fn run(&mut self, q: &DVector<f64>, qd: &DVector<f64>) {
        let (model, data) = (&self.model, &mut self.data);
        let tool = model.frame_point(model.tip, Vector3::zeros());
        forward_kinematics(model, data, q);
        point_jacobian(model, data, &tool, &mut self.j);
        crba(model, data, q);
        nonlinear_effects(model, data, q, qd);
        self.acc = point_bias_acceleration_from_nle(model, data, &tool);
    }

    fn run_world_rates(&mut self, q: &DVector<f64>, qd: &DVector<f64>) {
        let (model, data) = (&self.model, &mut self.data);
        let tool = model.frame_point(model.tip, Vector3::zeros());
        forward_kinematics(model, data, q);
        forward_kinematics_derivatives(model, data, qd);
        point_jacobian(model, data, &tool, &mut self.j);
        self.acc = point_bias_acceleration(data, &tool);
        crba(model, data, q);
        nonlinear_effects(model, data, q, qd);
    }
}

const USAGE: &str =
    "usage: vs_pinocchio URDF TOOL_FRAME CALLS_PER_BATCH BATCHES [rnea|crba|cycle|cycle_world_rates]";

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // `cargo bench` appends `--bench`.
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let (urdf, tool, calls, batches, only) = match args.as_slice() {
        [u, t, c, b] => (u, t, c, b, None),
        [u, t, c, b, k] => (u, t, c, b, Some(k.as_str())),
        _ => return Err(USAGE.into()),
    };
    let (calls, batches): (u64, u32) = (calls.parse()?, batches.parse()?);
    let model = RobotModel::from_urdf_file(urdf, tool)?;
    let n = model.nv();
    let [q, qd, qdd] = inputs(n);
    let mut cycle = Cycle {
        data: Data::new(&model),
        model,
        j: DMatrix::zeros(6, n),
        acc: nalgebra::Vector6::zeros(),
    };

    let model = &cycle.model.clone();
    let data = &mut Data::new(model);
    print_check("rnea", rnea(model, data, &q, &qd, &qdd).iter().copied());
    let m = crba(model, data, &q);
    print_check("crba", (0..n).flat_map(|c| (0..=c).map(move |r| m[(r, c)])));
    cycle.run_world_rates(&q, &qd);
    let (j, acc, nle) = (cycle.j.clone(), cycle.acc, cycle.data.nle.clone());
    cycle.run(&q, &qd);
    print_check("jacobian", cycle.j.iter().copied());
    print_check("acceleration", cycle.acc.iter().copied());
    print_check("nle", cycle.data.nle.iter().copied());
    // Both cycles compute the same (the tool's J̇ q̇ by two routes: to rounding).
    let err = (&cycle.j - j)
        .amax()
        .max((cycle.acc - acc).amax())
        .max((&cycle.data.nle - nle).amax());
    if err.is_nan() || err >= 1e-12 {
        return Err(format!("the two cycles differ by {err:e}").into());
    }

    // Consecutive calls alternate between q and q + 0.01: no call sees the q of the one
    // before (each kernel evaluates its joint transforms, see docs/performance.md).
    let qs = [q.add_scalar(0.01), q];
    let mut flip = 0;
    let mut next_q = || {
        flip ^= 1;
        black_box(&qs[flip])
    };
    // With a KERNEL argument, only that kernel runs (for callgrind: instructions per call
    // = the collected total / (CALLS × (BATCHES + 1))).
    let runs = |k: &str| only.is_none_or(|o| o == k);
    let calls_of = |k: &str| if runs(k) { calls } else { 0 };
    for b in 0..=batches {
        let rnea_ns = batch(calls_of("rnea"), || {
            rnea(model, data, next_q(), black_box(&qd), black_box(&qdd));
        });
        let crba_ns = batch(calls_of("crba"), || {
            black_box(crba(model, data, next_q()));
        });
        let cycle_ns = batch(calls_of("cycle"), || {
            cycle.run(next_q(), black_box(&qd));
            black_box(&cycle.acc);
        });
        let world_ns = batch(calls_of("cycle_world_rates"), || {
            cycle.run_world_rates(next_q(), black_box(&qd));
            black_box(&cycle.acc);
        });
        // Batch 0 is the warm-up.
        if b > 0 {
            println!("rnea {rnea_ns:.3}\ncrba {crba_ns:.3}\ncycle {cycle_ns:.3}");
            println!("cycle_world_rates {world_ns:.3}");
        }
    }
    Ok(())
}
