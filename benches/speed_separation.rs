//! Speed and separation monitoring's cost (issue 34: a step with `[speed_separation]` at
//! most 1.1× the same step without): `ssm/full_step` times `Runner::step` of
//! `scenes/ssm_approach.toml` while the person approaches and the references slow down
//! (3.5 s to 5 s: the distance queries, `S_p`, the scale's law and the scaled references,
//! the CLIK's included); `ssm/full_step_nossm` the same steps of its twin without the section;
//! `ssm/full_step_nossm_distances` the twin measuring the same link–person distances
//! (`[recording] clearance`): what the section costs beyond its distance queries.
//! No sink (the trace not kept), as `scene run --no-record` steps.
//!
//! Instruction counts (load-independent): `SSM_WINDOW=full_step` (or another bench's name)
//! runs that bench's window once, its steps in `window_steps`, instead of criterion:
//! `SSM_WINDOW=full_step valgrind --tool=callgrind --toggle-collect='*window_steps*'
//! target/release/deps/speed_separation-…` (docs/safety.md).
//!
//! The ratio on a shared machine: `SSM_RATIO=<pairs>` (scripts/bench_ssm_ratio.sh) times
//! the window of `full_step` and of `full_step_nossm` alternately (A B, B A, A B, …, each
//! run advanced to the window's start untimed), `<pairs>` times, and prints the median of
//! the pairs' ratios with their quartiles and extremes, by the wall clock and by the thread's
//! CPU time (which leaves out the waits for a core): load that drifts over seconds affects
//! both members of a pair alike.

use std::path::Path;
use std::time::{Duration, Instant};

use criterion::{criterion_group, Criterion};
use nullspace::scene::{NoSink, RunOptions, Runner, Scene};

/// The timed window (s).
const WINDOW: (f64, f64) = (3.5, 5.0);

fn load(name: &str, overrides: &[String]) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenes/{name}.toml"));
    Scene::load(&path, overrides).expect("scene loads")
}

/// A run of `scene` advanced to the window's start.
fn started(scene: &Scene) -> Runner<'_> {
    let options = RunOptions { keep_trace: false };
    let mut runner = Runner::with_options(scene, None, options).expect("runner");
    while runner.time() < WINDOW.0 {
        runner.step(&mut NoSink).expect("step");
    }
    runner
}

/// The benches: name, scene, overrides.
fn cases() -> [(&'static str, &'static str, Vec<String>); 3] {
    let clearance = vec!["recording.clearance=0.66".to_string()];
    [
        ("full_step", "ssm_approach", vec![]),
        ("full_step_nossm", "ssm_approach_nossm", vec![]),
        ("full_step_nossm_distances", "ssm_approach_nossm", clearance),
    ]
}

/// The window's steps of `runner`, once (for callgrind's `--toggle-collect`): how many.
#[inline(never)]
fn window_steps(runner: &mut Runner<'_>) -> usize {
    let mut n = 0;
    while runner.time() < WINDOW.1 {
        runner.step(&mut NoSink).expect("step");
        n += 1;
    }
    n
}

fn steps(c: &mut Criterion) {
    let mut g = c.benchmark_group("ssm");
    for (bench, name, overrides) in cases() {
        let scene = load(name, &overrides);
        let mut run: Option<Runner<'_>> = None;
        g.bench_function(bench, |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                let mut left = iters;
                while left > 0 {
                    let spent = run.as_ref().is_none_or(|r| r.time() >= WINDOW.1);
                    if spent {
                        run = Some(started(&scene));
                    }
                    let Some(runner) = run.as_mut() else {
                        return total;
                    };
                    let t0 = Instant::now();
                    while left > 0 && runner.time() < WINDOW.1 {
                        runner.step(&mut NoSink).expect("step");
                        left -= 1;
                    }
                    total += t0.elapsed();
                }
                total
            })
        });
    }
    g.finish();
}

criterion_group!(benches, steps);

/// The thread's CPU time (s): unlike the wall clock, it does not count the time the thread
/// waits for a core the machine's other processes hold.
fn thread_seconds() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `t` is a valid timespec to write; the clock id is a constant.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}

/// The wall and thread CPU time (s) a step of one window of `scene`: its steps from the
/// window's start (reached untimed) to its end.
fn window_time(scene: &Scene) -> (f64, f64) {
    let mut runner = started(scene);
    let (t0, c0) = (Instant::now(), thread_seconds());
    let n = window_steps(&mut runner).max(1) as f64;
    let cpu = thread_seconds() - c0;
    (t0.elapsed().as_secs_f64() / n, cpu / n)
}

/// The value at fraction `f` of the sorted `v` (nearest rank).
fn quantile(v: &[f64], f: f64) -> f64 {
    v[((v.len() - 1) as f64 * f).round() as usize]
}

/// One line of `SSM_RATIO`: the ratios' median, quartiles and range; both medians a step.
fn report(clock: &str, mut with: Vec<f64>, mut without: Vec<f64>) {
    let mut ratios: Vec<f64> = with.iter().zip(&without).map(|(a, b)| a / b).collect();
    for v in [&mut ratios, &mut with, &mut without] {
        v.sort_by(f64::total_cmp);
    }
    let us = |v: &[f64]| quantile(v, 0.5) * 1e6;
    println!(
        "{clock}: full_step / full_step_nossm over {} pairs: median {:.3} (quartiles \
         {:.3}–{:.3}, range {:.3}–{:.3}); medians {:.1} µs and {:.1} µs a step",
        ratios.len(),
        quantile(&ratios, 0.5),
        quantile(&ratios, 0.25),
        quantile(&ratios, 0.75),
        ratios[0],
        ratios[ratios.len() - 1],
        us(&with),
        us(&without),
    );
}

/// `SSM_RATIO=<pairs>`: the alternating pairs (module doc).
fn ratio(pairs: usize) {
    let cases = cases();
    let with = load(cases[0].1, &cases[0].2);
    let without = load(cases[1].1, &cases[1].2);
    // One untimed window each: the caches and the branch predictors warm.
    window_time(&with);
    window_time(&without);
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for k in 0..pairs {
        if k % 2 == 0 {
            a.push(window_time(&with));
            b.push(window_time(&without));
        } else {
            b.push(window_time(&without));
            a.push(window_time(&with));
        }
    }
    let wall = |v: &[(f64, f64)]| v.iter().map(|t| t.0).collect::<Vec<_>>();
    let cpu = |v: &[(f64, f64)]| v.iter().map(|t| t.1).collect::<Vec<_>>();
    report("wall", wall(&a), wall(&b));
    report("thread cpu", cpu(&a), cpu(&b));
}

fn main() {
    if let Ok(pairs) = std::env::var("SSM_RATIO") {
        match pairs.parse::<usize>() {
            Ok(n) if n > 0 => ratio(n),
            _ => {
                eprintln!("SSM_RATIO: a number of pairs ≥ 1, got '{pairs}'");
                std::process::exit(2);
            }
        }
        return;
    }
    if let Ok(which) = std::env::var("SSM_WINDOW") {
        let Some((_, name, overrides)) = cases().into_iter().find(|c| c.0 == which) else {
            eprintln!("SSM_WINDOW: no bench named '{which}'");
            std::process::exit(2);
        };
        let scene = load(name, &overrides);
        let mut runner = started(&scene);
        let n = window_steps(&mut runner);
        eprintln!("{which}: {n} steps of {name} from {} s", WINDOW.0);
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
