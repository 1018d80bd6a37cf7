//! Speed and separation monitoring's cost (issue 34: a step with `[speed_separation]` at
//! most 1.1× the same step without): `ssm/full_step` times `Runner::step` of
//! `scenes/ssm_approach.toml` while the person approaches and the references slow down
//! (3.5 s to 5 s: the distance queries, `S_p`, the scale's law and the scaled references,
//! the CLIK's included); `ssm/full_step_nossm` the same steps of its twin without the section;
//! `ssm/full_step_nossm_distances` the twin measuring the same link–person distances
//! (`[recording] clearance`): what the section costs beyond its distance queries.
//! No sink (the trace not kept), as `scene run --no-record` steps.

use std::path::Path;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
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

fn steps(c: &mut Criterion) {
    let mut g = c.benchmark_group("ssm");
    let clearance = vec!["recording.clearance=0.66".to_string()];
    for (bench, name, overrides) in [
        ("full_step", "ssm_approach", vec![]),
        ("full_step_nossm", "ssm_approach_nossm", vec![]),
        ("full_step_nossm_distances", "ssm_approach_nossm", clearance),
    ] {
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
criterion_main!(benches);
