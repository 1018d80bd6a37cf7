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

fn main() {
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
