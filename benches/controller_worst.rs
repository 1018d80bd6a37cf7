//! The worst case of the bounded controller step over 10⁵ consecutive control steps (issue
//! 37): the Case I and Case II controllers of `benches/common/cases.rs` with every bound of
//! `[controller.limits]` (`LimitsConfig::all()`: position with the 0.05-rad margin,
//! velocity, torque, the viable acceleration box) in a closed loop with the engine
//! (`SimWorld`, 1 ms in 4 substeps, as the scenes), their references moving so that the
//! bounds engage and release again and again:
//!
//! - **Case I** (position, orientation, joint 3 with the damped Eq. 30): the tool goes back
//!   and forth along the Case I line `x_i ↔ x_f` (cosine law, 6.75 s each way, through the
//!   joint-3 singularity), the orientation is held at `R_i`, and the joint-3 reference swings
//!   `0.4 + 2.7 sin(2π t / 9 s)` rad, beyond the joint's upper bound (2.917 rad with the
//!   margin): the joint-3 task and the self-motion drive joints into their bounds.
//! - **Case II** (position + the null-space impedance of Eq. 32 with `τ_msr`, impedance
//!   reference `q0`): the tool goes back and forth along the Case II line (cosine law, 5 s
//!   each way; at `x_f` joint 4 is beyond its margin, docs/limits.md), and a push on link 4
//!   (up to 30 N against link 4's elbow-plane normal, the direction the forearm of
//!   `case2_engine_msr` presses in, `sin²` over 3 s every 5 s) is felt through an ideal
//!   sensor (`τ_msr` = the push's joint torque `Jᵀ F` of the step before).
//!
//! Each `Controller::step` is timed alone by the thread's CPU clock
//! (`clock_gettime(CLOCK_THREAD_CPUTIME_ID)`, a preemption does not count; the two readings'
//! own cost is printed and not subtracted) after 2000 untimed steps; the references, the
//! push and the engine are not timed. Printed per case: the steps, how many had a bound
//! active (`LimitReport::active > 0` or a task scaled) and how many found the bounds
//! infeasible, a hash of every `τ` (a change of the solve that keeps its results keeps it),
//! then p50, p90, p99, p99.9, the max and the mean of the step's time (µs) over all steps
//! and over those with a bound active, and the step and state of the max.
//!
//! ```text
//! cargo bench --bench controller_worst                       # both cases, 10⁵ steps each
//! cargo bench --bench controller_worst -- --case 1 --steps 20000
//! ```
//!
//! For instruction counts (callgrind, `--toggle-collect='*Controller::step*'` on the bench
//! binary) the same loop with `--case` and `--steps`: docs/performance.md.

use std::f64::consts::PI;
use std::hint::black_box;

use nalgebra::{DMatrix, DVector, Matrix3, UnitQuaternion, Vector3};
use nullspace::control::*;
use nullspace::dynamics::{forward_kinematics, point_jacobian, point_position, Data};
use nullspace::model::{LinkPoint, RobotModel};
use nullspace::sim::{EngineConfig, SimWorld};

#[allow(dead_code)]
#[path = "common/cases.rs"]
mod cases;

type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// Untimed steps before the timed ones.
const WARM_UP: usize = 2000;

#[path = "common/clock.rs"]
mod clock;
use clock::thread_ns;

/// `x_i + σ(t) (x_f − x_i)` back and forth, `σ = ½ (1 − cos(π t / T))` (`T` each way), with
/// its velocity and acceleration.
fn back_and_forth(
    t: f64,
    from: Vector3<f64>,
    to: Vector3<f64>,
    each_way: f64,
) -> Reference<'static> {
    let w = PI / each_way;
    let d = to - from;
    Reference::Position {
        p: from + d * (0.5 * (1.0 - (w * t).cos())),
        v: d * (0.5 * w * (w * t).sin()),
        a: d * (0.5 * w * w * (w * t).cos()),
    }
}

/// `R_i` of the paper's Section 7.
fn r_i() -> UnitQuaternion<f64> {
    let r = Matrix3::new(-0.866, -0.5, 0.0, 0.5, -0.866, 0.0, 0.0, 0.0, 1.0);
    UnitQuaternion::from_matrix(&r)
}

/// The references of case `case` at `t` (module doc).
fn set_references(case: u8, t: f64, c: &mut Controller, q0: &DVector<f64>) -> Res<()> {
    let x_i = Vector3::new(0.0, -0.39, 0.61);
    if case == 1 {
        let x_f = Vector3::new(0.085, -0.085, 0.597);
        c.set_reference(0, back_and_forth(t, x_i, x_f, 6.75))?;
        c.set_reference(1, Reference::orientation(r_i()))?;
        let q3 = 0.4 + 2.7 * (2.0 * PI * t / 9.0).sin();
        c.set_reference(2, Reference::joints(&[q3]))?;
    } else {
        let x_f = Vector3::new(0.085, -0.085, 0.597);
        c.set_reference(0, back_and_forth(t, x_i, x_f, 5.0))?;
        c.set_reference(1, Reference::joints(q0.as_slice()))?;
    }
    Ok(())
}

/// The push of Case II at `t` (N, world frame): `−30 N · n · sin²(π τ / 3 s)` for the first
/// 3 s of every 5 s (`τ = t mod 5 s`), `n` link 4's normal in the elbow plane.
fn push(t: f64) -> Vector3<f64> {
    let tau = t % 5.0;
    let bump = if tau < 3.0 {
        (PI * tau / 3.0).sin().powi(2)
    } else {
        0.0
    };
    Vector3::new(0.0, 0.291, 0.957) * (-30.0 * bump)
}

/// The closed loop's own state: the engine, the push's kinematics, the readings.
struct Plant {
    sim: SimWorld,
    data: Data,
    jac: DMatrix<f64>,
    point: LinkPoint,
    q: DVector<f64>,
    qd: DVector<f64>,
    tau_msr: DVector<f64>,
}

impl Plant {
    fn new(model: &RobotModel, q0: &DVector<f64>) -> Res<Self> {
        let n = model.nv();
        let mut sim = SimWorld::new(model, &EngineConfig::default())?;
        sim.set_state(q0, &DVector::zeros(n))?;
        Ok(Self {
            sim,
            data: Data::new(model),
            jac: DMatrix::zeros(6, n),
            point: LinkPoint {
                body: 4,
                offset: Vector3::new(0.0, 0.0, 0.095),
            },
            q: q0.clone(),
            qd: DVector::zeros(n),
            tau_msr: DVector::zeros(n),
        })
    }

    /// Applies `tau` (and, in Case II, the push at `t`, whose `Jᵀ F` is the next step's
    /// `τ_msr`) and steps the engine; then reads the new state.
    fn step(&mut self, model: &RobotModel, tau: &DVector<f64>, pushed: bool, t: f64) -> Res<()> {
        self.sim.apply_joint_torques(tau)?;
        if pushed {
            let f = push(t);
            forward_kinematics(model, &mut self.data, &self.q);
            let at = point_position(&self.data, &self.point);
            point_jacobian(model, &self.data, &self.point, &mut self.jac);
            self.tau_msr.gemv_tr(1.0, &self.jac.rows(0, 3), &f, 0.0);
            self.sim.add_link_force(self.point.body, &at, &f)?;
        }
        self.sim.step()?;
        self.sim.read_state(&mut self.q, &mut self.qd)?;
        Ok(())
    }
}

/// What the timed steps gave.
struct Figures {
    /// Each timed step's time (ns).
    times: Vec<f64>,
    /// The times of the steps with a bound active.
    bound: Vec<f64>,
    active: usize,
    infeasible: usize,
    /// FNV-1a of the bits of every timed step's `τ`: a change of the solve that keeps its
    /// results keeps this.
    hash: u64,
    /// The slowest step: its time (ns), index and state.
    slowest: (f64, usize, DVector<f64>, DVector<f64>),
}

/// Runs case `case` for `WARM_UP + steps` steps; times the last `steps`.
fn run(model: &RobotModel, case: u8, steps: usize) -> Res<Figures> {
    let q0 = cases::q0();
    let config = if case == 1 {
        cases::case1()
    } else {
        cases::case2()
    };
    let mut c = Controller::with_limits(model, config, &LimitsConfig::all(), cases::PERIOD)?;
    let mut plant = Plant::new(model, &q0)?;
    let mut f = Figures {
        times: Vec::with_capacity(steps),
        bound: Vec::with_capacity(steps),
        active: 0,
        infeasible: 0,
        hash: 0xcbf2_9ce4_8422_2325,
        slowest: (0.0, 0, q0.clone(), q0.clone()),
    };
    let mut tau = DVector::zeros(model.nv());
    for k in 0..WARM_UP + steps {
        let t = k as f64 * cases::PERIOD.dt;
        set_references(case, t, &mut c, &q0)?;
        let t0 = thread_ns();
        let out = c.step(model, black_box(&plant.q), &plant.qd, &plant.tau_msr)?;
        let ns = thread_ns() - t0;
        tau.copy_from(&out.tau);
        if k >= WARM_UP {
            let r = c.limit_report().ok_or("no limit report")?;
            let active = r.active > 0 || r.scales.iter().any(|s| *s < 1.0);
            f.active += usize::from(active);
            if active {
                f.bound.push(ns);
            }
            f.infeasible += usize::from(!r.feasible);
            for x in tau.iter() {
                f.hash = (f.hash ^ x.to_bits()).wrapping_mul(0x0000_0100_0000_01b3);
            }
            if ns > f.slowest.0 {
                f.slowest = (ns, k, plant.q.clone(), plant.qd.clone());
            }
            f.times.push(ns);
        }
        plant.step(model, &tau, case == 2, t)?;
    }
    Ok(f)
}

/// The cost of the two clock readings around an empty span (median of 10⁴).
fn clock_cost() -> f64 {
    let mut v: Vec<f64> = (0..10_000)
        .map(|_| {
            let t0 = thread_ns();
            thread_ns() - t0
        })
        .collect();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// p50, p90, p99, p99.9 and the max of `times` (ns), in µs, sorting them.
fn percentiles(times: &mut [f64]) -> String {
    if times.is_empty() {
        return "none".into();
    }
    times.sort_by(f64::total_cmp);
    let n = times.len();
    let at = |p: f64| times[((n - 1) as f64 * p).round() as usize] * 1e-3;
    format!(
        "p50 {:.2}  p90 {:.2}  p99 {:.2}  p99.9 {:.2}  max {:.2}  (mean {:.2})",
        at(0.5),
        at(0.9),
        at(0.99),
        at(0.999),
        at(1.0),
        times.iter().sum::<f64>() / n as f64 * 1e-3
    )
}

fn report(case: u8, mut f: Figures) {
    let n = f.times.len();
    println!(
        "case {case}: {n} consecutive steps, a bound active in {} ({:.1} %), infeasible in {}, τ hash {:016x}",
        f.active,
        100.0 * f.active as f64 / n as f64,
        f.infeasible,
        f.hash
    );
    println!(
        "case {case}: step µs, all steps     {}",
        percentiles(&mut f.times)
    );
    println!(
        "case {case}: step µs, a bound active {}",
        percentiles(&mut f.bound)
    );
    let (ns, k, q, qd) = &f.slowest;
    println!(
        "case {case}: the max ({:.2} µs) at step {k} (t = {:.3} s), q = {:?}, q̇ = {:?}",
        ns * 1e-3,
        *k as f64 * cases::PERIOD.dt,
        q.as_slice(),
        qd.as_slice()
    );
}

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().collect();
    let value = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
    };
    let steps: usize = value("--steps")
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(100_000);
    let only: Option<u8> = value("--case").map(|s| s.parse()).transpose()?;
    let model = cases::lwr();
    println!(
        "clock readings: {:.0} ns per pair (not subtracted)",
        clock_cost()
    );
    for case in [1, 2] {
        if only.is_none_or(|c| c == case) {
            let f = run(&model, case, steps)?;
            report(case, f);
        }
    }
    Ok(())
}
