//! Joint bounds inside the hierarchy (`[controller.limits]`, issue 16): every bound holds
//! whenever the bounds alone can be met, the output is the paper's when nothing binds, the
//! higher tasks keep their accelerations when only the lowest task is infeasible, and the
//! scenes stay within their limits in the engine.

mod common;

use std::sync::atomic::AtomicBool;

use nalgebra::{DMatrix, DVector, Vector3};
use nullspace::control::*;

/// The engine's period: 1 ms in 4 substeps (the scenes' default).
const PERIOD: ControlPeriod = ControlPeriod {
    dt: 1e-3,
    substeps: 4,
};
use nullspace::model::RobotModel;
use nullspace::scene::{run, NoSink, Scene};

/// A small deterministic generator (xorshift), uniform in [lo, hi].
struct Rng(u64);
impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// Position task (kp 100, kd 20) then a joint task on `joint`.
fn two_tasks(joint: usize) -> ControllerConfig {
    ControllerConfig::pseudo_inverse(vec![
        TaskConfig::position("tool").kp(100.0).kd(20.0),
        TaskConfig::joints(&[joint]).kp(81.0).kd(18.0),
    ])
}

fn state(rng: &mut Rng, model: &RobotModel, speed: f64) -> (DVector<f64>, DVector<f64>) {
    let n = model.nv();
    let q = DVector::from_fn(n, |i, _| {
        let l = &model.joints[i].limits;
        rng.uniform(l.lower + 0.005, l.upper - 0.005)
    });
    let qd = DVector::from_fn(n, |i, _| {
        let v = model.joints[i].limits.velocity;
        rng.uniform(-speed * v, speed * v)
    });
    (q, qd)
}

/// The rows of the last step hold for the output: `lo ≤ q̈ ≤ hi` (box) and
/// `|τ| ≤ effort` for the torque actually returned.
fn bounds_hold(c: &Controller, model: &RobotModel, tol: f64, torque: bool) -> Result<(), String> {
    let (r, out) = (c.limit_report().expect("limits"), c.output());
    let n = model.nv();
    for i in 0..n {
        let a = out.qdd[i];
        let slack = tol * (1.0 + r.lo[i].abs().max(r.hi[i].abs()));
        if a < r.lo[i] - slack || a > r.hi[i] + slack {
            return Err(format!(
                "q̈{} = {a} outside [{}, {}]",
                i + 1,
                r.lo[i],
                r.hi[i]
            ));
        }
        let e = model.joints[i].limits.effort;
        if torque && out.tau[i].abs() > e + tol * (1.0 + e) {
            return Err(format!("τ{} = {} beyond ±{e}", i + 1, out.tau[i]));
        }
    }
    Ok(())
}

/// What an independent LP (phase 1 of the simplex method, [`phase_one`]) says of the rows of
/// the last step, `lo ≤ q̈ ≤ hi` (box) and `lo_t ≤ M q̈ ≤ hi_t` (torque rows).
#[derive(Debug, PartialEq)]
enum Lp {
    /// The least total violation of the rows over the box is above `1e-7` (N·m): no point
    /// meets them all (that least violation).
    Infeasible(f64),
    /// A point meeting every row within `1e-9 · (1 + |bound|)`, checked here.
    Feasible,
    /// Neither: the least total violation is below 1e-7 but the LP's point misses a row by
    /// more than 1e-9 relative (the worst relative miss).
    Borderline(f64),
}

/// Phase 1 of the simplex method on a dense tableau with Bland's rule, for
/// `{u ≥ 0 : A u ≤ b}`: one slack per row, an artificial for each row with `b_i < 0`,
/// `min Σ artificials`. Returns that minimum (0: feasible) and the point `u`.
fn phase_one(a: &DMatrix<f64>, b: &DVector<f64>) -> (f64, DVector<f64>) {
    let (m, n) = a.shape();
    let cols = n + 2 * m;
    let mut t = DMatrix::<f64>::zeros(m, cols + 1);
    let mut basis = vec![0; m];
    let mut cost = vec![0.0; cols];
    for i in 0..m {
        let sign = if b[i] < 0.0 { -1.0 } else { 1.0 };
        for j in 0..n {
            t[(i, j)] = sign * a[(i, j)];
        }
        t[(i, n + i)] = sign;
        t[(i, cols)] = sign * b[i];
        basis[i] = if sign < 0.0 { n + m + i } else { n + i };
        t[(i, n + m + i)] = f64::from(u8::from(sign < 0.0));
        cost[n + m + i] = 1.0;
    }
    for _ in 0..10_000 {
        // Reduced costs r_j = c_j − Σ_i c_B(i) T_ij; Bland: the first negative one enters.
        let reduced = |j: usize| cost[j] - (0..m).map(|i| cost[basis[i]] * t[(i, j)]).sum::<f64>();
        let Some(e) = (0..cols).find(|&j| !basis.contains(&j) && reduced(j) < -1e-12) else {
            break;
        };
        let leave = (0..m).filter(|&i| t[(i, e)] > 1e-12).min_by(|&i, &k| {
            let (ri, rk) = (t[(i, cols)] / t[(i, e)], t[(k, cols)] / t[(k, e)]);
            ri.total_cmp(&rk).then(basis[i].cmp(&basis[k]))
        });
        let Some(l) = leave else { break };
        let p = t[(l, e)];
        for j in 0..=cols {
            t[(l, j)] /= p;
        }
        for i in (0..m).filter(|&i| i != l) {
            let f = t[(i, e)];
            if f != 0.0 {
                for j in 0..=cols {
                    t[(i, j)] -= f * t[(l, j)];
                }
            }
        }
        basis[l] = e;
    }
    let mut u = DVector::zeros(n);
    let mut infeasibility = 0.0;
    for i in 0..m {
        if basis[i] < n {
            u[basis[i]] = t[(i, cols)];
        }
        infeasibility += cost[basis[i]] * t[(i, cols)];
    }
    (infeasibility, u)
}

/// The rows of the last step as `{u ≥ 0 : A u ≤ b}` (`q̈ = lo + u`, `u ≤ hi − lo`,
/// `lo_t − M lo ≤ M u ≤ hi_t − M lo`), solved by [`phase_one`], the point checked here.
fn lp_check(c: &Controller) -> Lp {
    lp_with(c, &DMatrix::zeros(0, 7), &DVector::zeros(0), 1e-9)
}

/// [`lp_check`] with equality rows `E q̈ = e` besides the step's rows (as `E u ≤ e − E lo`
/// and `−E u ≤ E lo − e`); a point must meet every row to `tol · (1 + |bound|)` to count as
/// feasible.
fn lp_with(c: &Controller, e_rows: &DMatrix<f64>, e: &DVector<f64>, tol: f64) -> Lp {
    let (r, m) = (c.limit_report().expect("limits"), &c.data().m);
    let n = m.nrows();
    let q = e_rows.nrows();
    let lo = DVector::from_fn(n, |i, _| r.lo[i]);
    assert!(
        lo.iter().chain(r.hi.iter()).all(|x| x.is_finite()),
        "finite rows"
    );
    let mlo = m * &lo;
    let elo = e_rows * &lo;
    let mut a = DMatrix::zeros(3 * n + 2 * q, n);
    let mut b = DVector::zeros(3 * n + 2 * q);
    for i in 0..n {
        a[(i, i)] = 1.0;
        b[i] = r.hi[i] - r.lo[i];
        for j in 0..n {
            a[(n + i, j)] = m[(i, j)];
            a[(2 * n + i, j)] = -m[(i, j)];
        }
        b[n + i] = r.hi[n + i] - mlo[i];
        b[2 * n + i] = mlo[i] - r.lo[n + i];
    }
    for i in 0..q {
        for j in 0..n {
            a[(3 * n + i, j)] = e_rows[(i, j)];
            a[(3 * n + q + i, j)] = -e_rows[(i, j)];
        }
        b[3 * n + i] = e[i] - elo[i];
        b[3 * n + q + i] = elo[i] - e[i];
    }
    let (infeasibility, u) = phase_one(&a, &b);
    if infeasibility > 1e-7 {
        return Lp::Infeasible(infeasibility);
    }
    let x = &lo + u;
    let (mx, ex) = (m * &x, e_rows * &x);
    let worst = (0..2 * n)
        .map(|k| {
            let v = if k < n { x[k] } else { mx[k - n] };
            let (lo, hi) = (r.lo[k], r.hi[k]);
            ((lo - v) / (1.0 + lo.abs())).max((v - hi) / (1.0 + hi.abs()))
        })
        .chain((0..q).map(|i| (ex[i] - e[i]).abs() / (1.0 + e[i].abs())))
        .fold(0.0, f64::max);
    if worst <= tol {
        Lp::Feasible
    } else {
        Lp::Borderline(worst)
    }
}

/// 10⁴ random states (joints anywhere in their range, up to 1.3× their velocity limit),
/// random references, margins and acceleration bounds. Every verdict is certified by an
/// independent LP of the same rows ([`lp_check`]): the solver says feasible ⇔ the LP finds
/// a point meeting every row to 1e-9 relative (infeasible ⇔ the LP's least total violation
/// is above 1e-7 N·m, with no borderline case between), and every case solved as feasible meets every bound to 1e-9 with the
/// torque actually sent (τ_msr included).
#[test]
fn every_bound_holds_on_random_states() {
    let model = common::lwr();
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let (mut feasible, mut binding, mut beyond) = (0, 0, 0);
    let (mut confirmed, mut refuted, mut borderline, mut agree) = (0, 0, 0, 0);
    let (mut worst_borderline, mut least): (f64, f64) = (0.0, f64::INFINITY);
    for trial in 0..10_000 {
        let mut cfg = LimitsConfig::all();
        cfg.margin = rng.uniform(0.0, 0.1);
        if trial % 2 == 0 {
            cfg.acceleration = Some((0..7).map(|_| rng.uniform(2.0, 40.0)).collect());
        }
        let joint = 1 + (trial % 7);
        let mut c = Controller::with_limits(&model, two_tasks(joint - 1), &cfg, PERIOD).unwrap();
        let (q, qd) = state(&mut rng, &model, 1.3);
        let tau_msr = DVector::from_fn(7, |_, _| rng.uniform(-3.0, 3.0));
        let p = Vector3::new(
            rng.uniform(-0.5, 0.5),
            rng.uniform(-0.5, 0.5),
            rng.uniform(0.2, 0.9),
        );
        c.set_reference(0, Reference::position(p)).unwrap();
        c.set_reference(1, Reference::joints(&[rng.uniform(-3.5, 3.5)]))
            .unwrap();
        c.step(&model, &q, &qd, &tau_msr).unwrap();
        let r = c.limit_report().unwrap().clone();
        binding += usize::from(r.scales.iter().any(|s| *s < 1.0) || r.active > 0);
        let lp = lp_check(&c);
        if r.feasible {
            feasible += 1;
            beyond += usize::from(bounds_hold(&c, &model, 1e-9, true).is_err());
            agree += usize::from(lp == Lp::Feasible);
            assert!(
                !matches!(lp, Lp::Infeasible(_)),
                "trial {trial}: solved, but the LP finds no point"
            );
        } else {
            match lp {
                Lp::Infeasible(v) => {
                    confirmed += 1;
                    least = least.min(v);
                }
                Lp::Feasible => refuted += 1,
                Lp::Borderline(v) => {
                    borderline += 1;
                    worst_borderline = worst_borderline.max(v);
                }
            }
        }
        for s in &r.scales {
            assert!((0.0..=1.0).contains(s), "trial {trial}: scale {s}");
        }
    }
    eprintln!(
        "{feasible} feasible ({agree} with an LP point within 1e-9), {binding} binding, \
         {beyond} beyond 1e-9; infeasible: {confirmed} confirmed by the LP (least total \
         violation {least:.2e} N·m), {refuted} refuted, \
         {borderline} borderline (worst {worst_borderline:.1e})"
    );
    assert_eq!(beyond, 0, "{beyond} of {feasible} beyond 1e-9");
    assert_eq!(
        refuted, 0,
        "{refuted} infeasible verdicts refuted by the LP"
    );
    assert_eq!(
        agree, feasible,
        "the LP finds a point for every feasible case"
    );
    assert_eq!(
        borderline, 0,
        "{borderline} infeasible verdicts within the LP tolerance"
    );
    assert!(feasible > 5_000, "{feasible} feasible of 10⁴");
    assert!(binding > 3_000, "the bounds bind on {binding} of 10⁴ only");
}

/// Where the hierarchy's output meets every bound, the bounded controller returns it bit
/// for bit (≤ 1e-12 asked; 0 found), on random slow states in the middle of the range.
#[test]
fn the_output_is_the_papers_when_nothing_binds() {
    let model = common::lwr();
    let mut rng = Rng(7);
    let mut compared = 0;
    for _ in 0..2_000 {
        let cfg = LimitsConfig::all();
        let mut bounded = Controller::with_limits(&model, two_tasks(2), &cfg, PERIOD).unwrap();
        let mut plain = Controller::new(&model, two_tasks(2)).unwrap();
        let (mut q, qd) = state(&mut rng, &model, 0.1);
        q *= 0.5;
        let tool = plain.tool_position(&model, &q);
        let p = tool + Vector3::new(0.01, -0.01, 0.01);
        for c in [&mut bounded, &mut plain] {
            c.set_reference(0, Reference::position(p)).unwrap();
            c.set_reference(1, Reference::joints(&[q[2] + 0.05]))
                .unwrap();
        }
        let zero = DVector::zeros(7);
        let t_plain = plain.step(&model, &q, &qd, &zero).unwrap().tau.clone();
        let t_bounded = bounded.step(&model, &q, &qd, &zero).unwrap().tau.clone();
        let r = bounded.limit_report().unwrap();
        if r.active == 0 && r.scales.iter().all(|s| *s == 1.0) {
            compared += 1;
            assert!(
                (&t_plain - &t_bounded).amax() <= 1e-12,
                "{t_plain} vs {t_bounded}"
            );
        }
    }
    assert!(
        compared > 1_500,
        "only {compared} states without a binding bound"
    );
}

/// The paper's priority property with the bounds active: an acceleration box that holds
/// `0` and the first task's own `q̈_1` but not the full `q̈_c` (only the lowest task is
/// infeasible) leaves the first task's acceleration `J_1 q̈` unchanged (to 1e-9) while the
/// lowest task gives way (scaled, or its joint held).
#[test]
fn the_higher_task_keeps_its_acceleration_when_only_the_lowest_is_infeasible() {
    let model = common::lwr();
    let mut rng = Rng(11);
    let mut checked = 0;
    for trial in 0..500 {
        let joint = trial % 7;
        let (q, qd) = state(&mut rng, &model, 0.3);
        let p = Vector3::new(
            rng.uniform(-0.5, 0.5),
            rng.uniform(-0.5, 0.5),
            rng.uniform(0.2, 0.9),
        );
        let qj = [rng.uniform(-2.0, 2.0)];
        let zero = DVector::zeros(7);
        let one =
            ControllerConfig::pseudo_inverse(vec![TaskConfig::position("tool").kp(100.0).kd(20.0)]);
        let mut first = Controller::new(&model, one).unwrap();
        first.set_reference(0, Reference::position(p)).unwrap();
        let qdd1 = first.step(&model, &q, &qd, &zero).unwrap().qdd.clone();
        let mut nominal = Controller::new(&model, two_tasks(joint)).unwrap();
        nominal.set_reference(0, Reference::position(p)).unwrap();
        nominal.set_reference(1, Reference::joints(&qj)).unwrap();
        let qdd = nominal.step(&model, &q, &qd, &zero).unwrap().qdd.clone();
        // A box just around q̈_1 (and 0), which the full q̈_c leaves.
        let a: Vec<f64> = (0..7).map(|i| qdd1[i].abs() * 1.05 + 1e-3).collect();
        if (0..7).all(|i| qdd[i].abs() <= a[i]) {
            continue;
        }
        let mut cfg = LimitsConfig {
            position: false,
            velocity: false,
            torque: false,
            acceleration: Some(a),
            ..LimitsConfig::all()
        };
        cfg.margin = 0.0;
        let mut bounded = Controller::with_limits(&model, two_tasks(joint), &cfg, PERIOD).unwrap();
        bounded.set_reference(0, Reference::position(p)).unwrap();
        bounded.set_reference(1, Reference::joints(&qj)).unwrap();
        let out = bounded.step(&model, &q, &qd, &zero).unwrap().qdd.clone();
        let j1 = &bounded.task(0).unwrap().j;
        let d = j1 * (&out - &qdd);
        assert!(d.amax() < 1e-9, "trial {trial}: J₁ q̈ moved by {}", d.amax());
        bounds_hold(&bounded, &model, 1e-9, false).unwrap();
        let r = bounded.limit_report().unwrap();
        assert_eq!(r.scales[0], 1.0, "trial {trial}: the first task was scaled");
        checked += 1;
    }
    assert!(
        checked > 100,
        "only {checked} cases with the lowest task infeasible"
    );
}

fn run_scene(name: &str) -> nullspace::scene::RunOutcome {
    run_scene_with(name, &[])
}

fn run_scene_with(name: &str, overrides: &[String]) -> nullspace::scene::RunOutcome {
    let path = common::repo(&format!("scenes/{name}.toml"));
    let s = Scene::load(&path, overrides).expect("scene");
    let out = run(&s, None, &mut NoSink, &AtomicBool::new(false)).expect("run starts");
    assert!(out.stopped.is_none(), "{name}: {:?}", out.stopped);
    out
}

/// The bounds over a whole run in the engine: every joint within `margin` − 1 mrad
/// of its limits, `|q̇|` ≤ 1.01 × its limit, no clamped step, no hard stop. Returns the
/// run's limit figures.
fn within_limits(
    out: &nullspace::scene::RunOutcome,
    margin: f64,
) -> nullspace::record::LimitFigures {
    let l = out.summary.limits.clone().expect("limit figures");
    assert!(l.position_margin_min >= margin - 1e-3, "{l:?}");
    assert!(l.velocity_ratio_max <= 1.01, "{l:?}");
    assert_eq!((l.steps_clamped, l.stops_hit), (0, 0), "{l:?}");
    l
}

/// `limits_reach`: over the whole run in the engine, every joint within its margin − 1 mrad,
/// `|q̇|` ≤ 1.01 × its limit, no clamped step, no hard stop, the tool on its line (≤ 0.1
/// mm); its twin without bounds hits the stop and leaves the line by more than 1 cm.
#[test]
fn limits_reach_stays_within_its_limits_and_on_its_line() {
    let out = run_scene("limits_reach");
    let l = within_limits(&out, 0.05);
    assert!(l.steps_limited > 1000, "the bound is active ({l:?})");
    assert!(out.summary.ee_err_max < 1e-4, "{}", out.summary.ee_err_max);
    // Joint 6 held at its bound comes to rest there: the joint task's scale does not
    // alternate step by step (7555 jumps > 0.1 in 8000 steps with the ½dt² position row).
    let s2 = out.trace.column("task2_scale").expect("scale column");
    let jumps = s2.windows(2).filter(|w| (w[1] - w[0]).abs() > 0.1).count();
    assert!(jumps < 20, "the joint task's scale jumps {jumps} times");
    let twin = run_scene("limits_reach_nolimits");
    let t = twin.summary.limits.expect("a stop was hit");
    assert!(t.stops_hit > 0, "{t:?}");
    assert!(
        twin.summary.ee_err_max > 1e-2,
        "{}",
        twin.summary.ee_err_max
    );
    assert!(out
        .trace
        .events
        .iter()
        .any(|e| e.text.contains("held at a bound")));
    assert!(twin
        .trace
        .events
        .iter()
        .any(|e| e.text.contains("hard stop")));
}

/// `case1_dls_torque`: the singularity crossing, with the torque bound in the solve, has no
/// clamped step (`case1_dls` clamps), and the commanded |τ| stays within the efforts.
#[test]
fn case1_with_the_torque_bound_clamps_no_step() {
    let out = run_scene("case1_dls_torque");
    let l = out.summary.limits.expect("limit figures");
    assert_eq!(l.steps_clamped, 0, "{l:?}");
    assert_eq!(out.summary.saturated_steps, 0);
    assert!(l.torque_ratio_max <= 1.0 + 1e-9, "{l:?}");
    let trace = &out.trace;
    let s3 = trace.column("task3_scale").expect("scale column");
    assert!(s3.iter().any(|s| *s < 1.0), "the lowest task gives way");
    let s1 = trace.column("task1_scale").expect("scale column");
    assert!(
        s1.iter().all(|s| *s == 1.0),
        "the position task is never scaled"
    );
}

/// `case2_engine_msr_limits`: the push holds joint 4 at its bound (margin 0.025) and the
/// tool on its point (≤ 1e-4 m), velocity ≤ 1.01 × limit, no clamped step, no hard stop.
#[test]
fn case2_with_bounds_stops_yielding_at_the_bound() {
    let out = run_scene("case2_engine_msr_limits");
    let l = within_limits(&out, 0.025);
    assert!(l.steps_limited > 100, "the push reaches the bound ({l:?})");
    assert!(out.summary.ee_err_max < 1e-4, "{}", out.summary.ee_err_max);
}

/// `case2_engine_msr_limits` at margin 0.05: joints 4 and 6 end up held together, which
/// leaves the position task nearly singular (σ_min 6e-4 of 0.256); `bounded::TASK_CONDITION`
/// refuses such rows (the task is scaled instead), so the tool stays within 5 mm (it was
/// kicked 0.17 m off) and every bound holds.
#[test]
fn case2_at_margin_005_keeps_the_tool_near_its_line() {
    let margin = vec!["controller.limits.margin=0.05".to_string()];
    let out = run_scene_with("case2_engine_msr_limits", &margin);
    // Under the push a joint passes its margin by up to 5 mrad (4.9 mrad measured with the
    // vendored engine's last bits, 0.2 mrad before): the plant is pushed, the bound is the
    // controller's.
    within_limits(&out, 0.045);
    assert!(out.summary.ee_err_max < 5e-3, "{}", out.summary.ee_err_max);
}

/// Bad limits are one-line errors naming the field; unsupported combinations are named.
#[test]
fn bad_limits_are_rejected_with_their_field() {
    let model = common::lwr();
    let mut cfg = LimitsConfig::all();
    cfg.margin = 3.0;
    let e = Controller::with_limits(&model, two_tasks(2), &cfg, PERIOD).unwrap_err();
    assert!(e.to_string().contains("limits.margin"), "{e}");
    let mut cfg = LimitsConfig::all();
    cfg.acceleration = Some(vec![1.0; 3]);
    let e = Controller::with_limits(&model, two_tasks(2), &cfg, PERIOD).unwrap_err();
    assert!(e.to_string().contains("limits.acceleration"), "{e}");
    let torque_level = ControllerConfig {
        controller: ControllerKind::TorqueLevel,
        ..two_tasks(2)
    };
    // The torque level (Eq. 47) takes the bounds like every formulation.
    Controller::with_limits(&model, torque_level, &LimitsConfig::all(), PERIOD).unwrap();
    let text = "[controller.limits]\nposition = true\nbogus = 1\n";
    let base = std::fs::read_to_string(common::repo("scenes/limits_reach.toml")).unwrap();
    let dir = std::env::temp_dir().join("nullspace_limits_bad");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.toml");
    let bad = base
        .replace("[controller.limits]\n", "[controller.limits]\nbogus = 1\n")
        .replace("../robots", &common::repo("robots").display().to_string());
    assert_ne!(bad, base, "{text}");
    std::fs::write(&path, bad).unwrap();
    let e = Scene::load(&path, &[]).unwrap_err().to_string();
    assert!(
        e.contains("controller.limits") && e.contains("bogus"),
        "{e}"
    );
}

/// A state near the bounds and moving towards them: each joint with probability 0.6 within
/// `[−3, 30]` mrad of its margin band's edge (negative: past it), moving towards that edge at
/// up to 0.8 of its velocity limit; the rest anywhere in the band, up to half speed.
fn near_bounds(rng: &mut Rng, model: &RobotModel, margin: f64) -> (DVector<f64>, DVector<f64>) {
    let n = model.nv();
    let (mut q, mut qd) = (DVector::zeros(n), DVector::zeros(n));
    for i in 0..n {
        let l = &model.joints[i].limits;
        let (lo, hi) = (l.lower + margin, l.upper - margin);
        if rng.uniform(0.0, 1.0) < 0.6 {
            let d = rng.uniform(-0.003, 0.03);
            let toward = rng.uniform(0.0, 0.8) * l.velocity;
            if rng.uniform(0.0, 1.0) < 0.5 {
                (q[i], qd[i]) = (hi - d, toward);
            } else {
                (q[i], qd[i]) = (lo + d, -toward);
            }
        } else {
            q[i] = rng.uniform(lo, hi);
            qd[i] = rng.uniform(-0.5, 0.5) * l.velocity;
        }
    }
    (q, qd)
}

/// Position task then a joint task, with the inverse `kind`.
fn two_tasks_with(kind: InverseKind, joint: usize) -> ControllerConfig {
    ControllerConfig::priority(
        kind,
        vec![
            TaskConfig::position("tool").kp(100.0).kd(20.0),
            TaskConfig::joints(&[joint]).kp(81.0).kd(18.0),
        ],
    )
}

/// Counts of [`lexicographic_scales_hold_against_an_lp`].
#[derive(Debug, Default)]
struct Verdicts {
    states: usize,
    box_excludes_zero: usize,
    torque_binding: usize,
    infeasible_bounds: usize,
    full_fits: usize,
    scaled: usize,
    scaled_to_zero: usize,
    given_up: usize,
    given_up_thin: usize,
    borderline: usize,
}

/// Issue 30 (a), (b), on 10⁴ states near the bounds and moving towards them (boxes that
/// exclude 0, torque rows binding), for both inverses. For each task `k`, with the tasks
/// above held at the accelerations the controller achieved, an independent LP ([`lp_with`])
/// decides whether the task's full command `ẍ^h` (the unbounded hierarchy's) fits the bounds:
/// if it does, the task is not scaled and gets `ẍ^h`; if the task is scaled, `J q̈ + J̇ q̇ =
/// s ẍ^h` (direction kept) and the LP finds no point at `s + 1e-6` (the scale is the largest).
#[test]
fn lexicographic_scales_hold_against_an_lp() {
    let model = common::lwr();
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    let mut v = Verdicts::default();
    for trial in 0..10_000 {
        let kind = [InverseKind::Pseudo, InverseKind::DynamicallyConsistent][trial % 2];
        let joint = (trial / 2) % 7;
        let mut cfg = LimitsConfig::all();
        cfg.margin = rng.uniform(0.02, 0.08);
        if trial % 3 == 0 {
            cfg.acceleration = Some((0..7).map(|_| rng.uniform(5.0, 40.0)).collect());
        }
        let mut bounded =
            Controller::with_limits(&model, two_tasks_with(kind, joint), &cfg, PERIOD).unwrap();
        let mut plain = Controller::new(&model, two_tasks_with(kind, joint)).unwrap();
        let (q, qd) = near_bounds(&mut rng, &model, cfg.margin);
        let tool = plain.tool_position(&model, &q);
        let reach = rng.uniform(0.0, 0.3);
        let p = tool
            + reach
                * Vector3::new(
                    rng.uniform(-1.0, 1.0),
                    rng.uniform(-1.0, 1.0),
                    rng.uniform(-1.0, 1.0),
                );
        let qj = [rng.uniform(-3.0, 3.0)];
        let tau_msr = DVector::from_fn(7, |_, _| rng.uniform(-5.0, 5.0));
        for c in [&mut bounded, &mut plain] {
            c.set_reference(0, Reference::position(p)).unwrap();
            c.set_reference(1, Reference::joints(&qj)).unwrap();
            c.step(&model, &q, &qd, &tau_msr).unwrap();
        }
        certify(trial, &model, &bounded, &plain, &mut v);
    }
    eprintln!("{v:?}");
    assert!(v.box_excludes_zero > 8_000, "{v:?}");
    assert!(v.torque_binding > 300, "{v:?}");
    assert!(v.full_fits > 5_000 && v.scaled > 300, "{v:?}");
    assert!(v.borderline < v.states / 100, "{v:?}");
    assert!(v.given_up_thin < v.states / 200, "{v:?}");
}

/// The verdicts of one state, as [`lexicographic_scales_hold_against_an_lp`] says.
fn certify(
    trial: usize,
    model: &RobotModel,
    bounded: &Controller,
    plain: &Controller,
    v: &mut Verdicts,
) {
    let r = bounded.limit_report().unwrap();
    v.states += 1;
    v.box_excludes_zero += usize::from((0..7).any(|i| r.lo[i] > 0.0 || r.hi[i] < 0.0));
    let out = bounded.output();
    let binding = (0..7).any(|i| {
        let e = model.joints[i].limits.effort;
        out.tau[i].abs() > e * (1.0 - 1e-6)
    });
    v.torque_binding += usize::from(binding);
    if !r.feasible {
        v.infeasible_bounds += 1;
        return;
    }
    bounds_hold(bounded, model, 1e-9, true).unwrap_or_else(|e| panic!("trial {trial}: {e}"));
    let (x, h) = (&out.qdd, &plain.output().qdd);
    let mut rows: Vec<DVector<f64>> = Vec::new();
    let mut vals: Vec<f64> = Vec::new();
    for k in 0..2 {
        let t = bounded.task(k).unwrap();
        let xh = &t.j * h + &t.bias;
        let got = &t.j * x + &t.bias;
        let level = |s: f64| {
            let m = t.j.nrows();
            let e = DMatrix::from_fn(rows.len() + m, 7, |i, j| {
                if i < rows.len() {
                    rows[i][j]
                } else {
                    t.j[(i - rows.len(), j)]
                }
            });
            let target = DVector::from_fn(rows.len() + m, |i, _| {
                if i < vals.len() {
                    vals[i]
                } else {
                    s * xh[i - vals.len()] - t.bias[i - vals.len()]
                }
            });
            // Feasible to the solver's own tolerance (1e-11 relative; 1e-11..1e-9 and an
            // infeasibility below 1e-7 count as borderline).
            lp_with(bounded, &e, &target, 1e-11)
        };
        let s = r.scales[k];
        let tol = 1e-7 * (1.0 + xh.amax());
        match level(1.0) {
            Lp::Feasible => {
                v.full_fits += 1;
                assert_eq!(
                    s, 1.0,
                    "trial {trial}: task {k} fits in full but is scaled to {s}"
                );
                assert!(
                    (&got - &xh).amax() <= tol,
                    "trial {trial}: task {k} gets {got}, not {xh}"
                );
            }
            Lp::Borderline(_) => v.borderline += 1,
            Lp::Infeasible(_) if s == 0.0 && !matches!(level(0.0), Lp::Feasible) => {
                v.given_up += 1;
                break;
            }
            // Given up although a point within 1e-9 exists at s = 0: the levels above were
            // scaled to their largest, leaving a face of the rows thinner than rounding.
            Lp::Infeasible(_)
                if s == 0.0
                    && (&got - 0.0 * &xh).amax() > tol
                    && k > 0
                    && r.scales[k - 1] < 1.0 =>
            {
                v.given_up_thin += 1;
                break;
            }
            Lp::Infeasible(_) => {
                v.scaled += 1;
                v.scaled_to_zero += usize::from(s == 0.0);
                assert!(
                    s < 1.0,
                    "trial {trial}: task {k} does not fit in full, scale {s}"
                );
                let dir = (&got - s * &xh).amax();
                assert!(
                    dir <= tol,
                    "trial {trial}: task {k} turned: J q̈ + J̇q̇ − s ẍ^h = {dir} (s = {s}, at 0: {:?}, {r:?})",
                    level(0.0)
                );
                let above = level((s + 1e-6).min(1.0));
                assert!(
                    !matches!(above, Lp::Feasible),
                    "trial {trial}: task {k} scaled to {s}, but s + 1e-6 fits"
                );
            }
        }
        for i in 0..t.j.nrows() {
            rows.push(t.j.row(i).transpose());
            vals.push(got[i] - t.bias[i]);
        }
    }
}

/// Issue 30's scene and its twin with Case I's Eq. (23) damping task at the bottom: every
/// joint within its margin (to 0.1 mrad), `|q̇| ≤ 1.001 v_max`, no clamped step, no stop,
/// the tool within 1e-4 m of its point, and the position task never scaled.
#[test]
fn limits_pull_holds_the_tool_while_the_joint_task_gives_way() {
    for name in ["limits_pull", "limits_pull_damped"] {
        let out = run_scene(name);
        let l = out.summary.limits.as_ref().expect("limit figures");
        assert!(
            l.position_margin_min >= 0.05 - 1e-4,
            "{name}: {}",
            l.position_margin_min
        );
        assert!(
            l.velocity_ratio_max <= 1.001,
            "{name}: {}",
            l.velocity_ratio_max
        );
        assert_eq!(
            (l.steps_clamped, l.stops_hit, l.steps_infeasible),
            (0, 0, 0),
            "{name}"
        );
        assert!(
            out.summary.ee_err_max < 1e-4,
            "{name}: {}",
            out.summary.ee_err_max
        );
        let trace = &out.trace;
        let scale = trace.column("task1_scale").expect("task1_scale");
        assert!(
            scale.iter().all(|s| *s == 1.0),
            "{name}: the position task was scaled"
        );
        let given = trace.column("task2_scale").expect("task2_scale");
        assert!(
            given.iter().any(|s| *s < 1.0),
            "{name}: the joint task never gave way"
        );
    }
}

/// A start outside the margin band (`limits_reach` with `margin = 0.55`: joints 4 and 6 start
/// 0.027 rad beyond it): a warning at load and an event at t = 0, and the bounded solve
/// brings each joint inside the band within 1 s, decelerating within the scene's
/// acceleration bound (10 rad/s²), and keeps it there.
#[test]
fn a_start_outside_the_margin_band_is_a_warning_and_is_brought_inside() {
    let margin = 0.55;
    let path = common::repo("scenes/limits_reach.toml");
    let set = [format!("controller.limits.margin={margin}")];
    let s = Scene::load(&path, &set).expect("scene");
    let warnings = nullspace::scene::check(&s, None).expect("checks");
    for j in [4, 6] {
        let w = format!("limits: joint {j} starts at q0");
        assert!(
            warnings.iter().any(|x| x.starts_with(&w)),
            "{w}: {warnings:?}"
        );
    }
    assert_eq!(warnings.len(), 2, "{warnings:?}");
    let out = run_scene_with("limits_reach", &set);
    let at_start: Vec<_> = out.trace.events.iter().filter(|e| e.t == 0.0).collect();
    assert!(
        at_start
            .iter()
            .any(|e| e.text.contains("joint 6 starts at q0")),
        "{at_start:?}"
    );
    let dt = 1e-3;
    for j in [4usize, 6] {
        let l = &s.model.joints[j - 1].limits;
        let (lo, hi) = (l.lower + margin, l.upper - margin);
        let q = out.trace.column(&format!("q{j}")).expect("q column");
        let qd = out.trace.column(&format!("qd{j}")).expect("qd column");
        let inside = |x: f64| x >= lo - 1e-4 && x <= hi + 1e-4;
        let first = q.iter().position(|&x| inside(x)).expect("comes inside");
        assert!(
            first as f64 * dt < 1.0,
            "joint {j} inside after {first} steps"
        );
        let left = q[first..].iter().filter(|&&x| !inside(x)).count();
        assert_eq!(left, 0, "joint {j} leaves the band again");
        let decel = qd[..first + 50]
            .windows(2)
            .map(|w| ((w[1] - w[0]) / dt).abs())
            .fold(0.0, f64::max);
        assert!(decel <= 10.0 * 1.05, "joint {j}: |q̈| up to {decel} rad/s²");
    }
}
