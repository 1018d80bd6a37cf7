//! `scene`: run the paper's scenes (and yours) and compare them.
//!
//! `scene` alone runs the default scene; `scene run FILE.toml`, `scene compare A.toml B.toml`,
//! `scene list`. Every flag: docs/command.md.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use nullspace::record::rerun::{CompareView, COMPARISON};
use nullspace::record::{
    plot_compare, plot_run, summary_table, RecordTarget, Recorder, Summary, Trace,
};
use nullspace::scene::{recorded_obstacles, run_spec, summary_shape, RunError, Scene};
use nullspace::sweep::{
    expect, job::run_ms, parallel, run_recorded, start_recording, Expectation, Job, Progress,
};

mod out;
mod sweep_cmd;

use out::{out, outln};

/// The scene `scene` runs when given no arguments.
const DEFAULT_SCENE: &str = "scenes/case2_engine_msr.toml";

#[derive(Parser, Debug)]
#[command(
    name = "scene",
    version,
    about = "Run and compare multi-priority control scenes"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run one scene.
    Run {
        /// Scene file.
        scene: PathBuf,
        #[command(flatten)]
        opts: Options,
    },
    /// Run several scenes into one recording (each under its own prefix) and compare them.
    Compare {
        /// Scene files (two or more).
        #[arg(num_args = 2.., required = true)]
        scenes: Vec<PathBuf>,
        #[command(flatten)]
        opts: Options,
    },
    /// Run one scene many times with fields varied, on every core; one row per run in
    /// `summary.csv`.
    Sweep(sweep_cmd::SweepArgs),
    /// Join the `summary.csv` files of the shards of one sweep.
    SweepMerge(sweep_cmd::MergeArgs),
    /// Check scene files without running them: everything `run` checks before its first
    /// step (the engine set-up included), with the same errors and exit code.
    Check {
        /// Scene files.
        #[arg(num_args = 1.., required = true)]
        scenes: Vec<PathBuf>,
        #[command(flatten)]
        run: RunArgs,
    },
    /// Print a scene's geometry at t = 0 without running it: every link frame, every robot
    /// collider, every obstacle part (shape, sizes, world pose) and each obstacle's distance
    /// to each link.
    Inspect {
        /// Scene file.
        scene: PathBuf,
        /// Override a scene field (as for `run`).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// List the scenes in `scenes/`.
    List {
        /// Folder to list.
        #[arg(long, default_value = "scenes")]
        dir: PathBuf,
    },
}

#[derive(Args, Debug, Default, Clone)]
struct Options {
    /// Write the recording to this `.rrd` file (default `recordings/<scene>.rrd`).
    #[arg(long, value_name = "FILE.rrd")]
    save: Option<PathBuf>,
    /// Start a Rerun viewer (bound to 127.0.0.1) and stream to it.
    #[arg(long, conflicts_with_all = ["connect", "save", "no_record"])]
    spawn: bool,
    /// Stream to a running viewer (default 127.0.0.1:9876).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "127.0.0.1:9876", conflicts_with_all = ["save", "no_record"])]
    connect: Option<String>,
    /// Record nothing.
    #[arg(long, conflicts_with = "save")]
    no_record: bool,
    /// Write the trace as CSV (for `compare`: a folder, one `<scene>.csv` per run).
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    /// Write PNG figures into this folder.
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
    #[command(flatten)]
    run: RunArgs,
    /// Runs at the same time for `compare` (default: the number of cores).
    #[arg(long, value_name = "N")]
    jobs: Option<usize>,
    /// `compare`: the runs side by side in the 3-D view, or overlaid (each in its colour).
    #[arg(long, value_enum, default_value_t = Layout::SideBySide)]
    layout: Layout,
    /// `compare --layout side-by-side`: the axis along which each run's world is offset.
    #[arg(long, value_enum, default_value_t = Axis::Y)]
    offset_axis: Axis,
    /// `compare --layout side-by-side`: distance between two runs (m).
    #[arg(long, value_name = "M", default_value_t = 1.5)]
    spacing: f64,
}

/// What every run takes: `run`, `compare` and `sweep`.
#[derive(Args, Debug, Default, Clone)]
pub(crate) struct RunArgs {
    /// Simulate this many seconds instead of the scene's duration.
    #[arg(long, value_name = "S")]
    duration: Option<f64>,
    /// Override a scene field, e.g. `--set controller.kind=torque_level`, `--set tasks.0.kp=50`
    /// (`sweep`: in every run, before the varied fields).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Check the summary of every run, e.g. `--expect "tool_err_max < 1e-4"` (repeatable;
    /// exit code 3 if one fails). Figures: see docs/sweeps.md.
    #[arg(long = "expect", value_name = "EXPR")]
    expect: Vec<String>,
}

/// How `compare` shows its runs in the 3-D view.
#[derive(clap::ValueEnum, Clone, Copy, Debug, Default, PartialEq, Eq)]
enum Layout {
    /// Each run's world offset along `--offset-axis`, labelled with its scene name.
    #[default]
    SideBySide,
    /// All runs in the same place, robot and tool path in the run's colour.
    Overlay,
}

/// A base-frame axis.
#[derive(clap::ValueEnum, Clone, Copy, Debug, Default, PartialEq, Eq)]
enum Axis {
    X,
    #[default]
    Y,
    Z,
}

/// The 3-D placement of a comparison's runs from the command line.
fn compare_view(opts: &Options) -> CompareView {
    match opts.layout {
        Layout::Overlay => CompareView::Overlay,
        Layout::SideBySide => CompareView::SideBySide {
            axis: match opts.offset_axis {
                Axis::X => [1.0, 0.0, 0.0],
                Axis::Y => [0.0, 1.0, 0.0],
                Axis::Z => [0.0, 0.0, 1.0],
            },
            spacing: opts.spacing,
        },
    }
}

fn target(opts: &Options, default_name: &str) -> RecordTarget {
    if opts.no_record {
        RecordTarget::None
    } else if opts.spawn {
        RecordTarget::Spawn
    } else if let Some(addr) = &opts.connect {
        RecordTarget::Connect(addr.clone())
    } else {
        RecordTarget::File(
            opts.save
                .clone()
                .unwrap_or_else(|| PathBuf::from(format!("recordings/{default_name}.rrd"))),
        )
    }
}

/// Tells `recorder` which runs a comparison of `scenes` holds, so that the viewer layout
/// goes ahead of their data.
fn announce(recorder: &Recorder, scenes: &[Scene], opts: &Options) -> Result<()> {
    let obstacles: Vec<_> = scenes.iter().map(recorded_obstacles).collect();
    let specs: Vec<_> = scenes
        .iter()
        .zip(&obstacles)
        .map(|(s, o)| {
            let duration = opts.run.duration.unwrap_or(s.file.duration);
            run_spec(s, &s.name, o, duration)
        })
        .collect();
    recorder.announce(&specs).context("recording")?;
    Ok(())
}

/// The number of cores (the default of `--jobs`).
pub(crate) fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// An overall progress bar of `total_ms` simulated milliseconds, when stdout is a terminal.
pub(crate) fn progress_bar(total_ms: u64, message: String) -> Progress {
    Progress::new(std::io::stdout().is_terminal().then(|| {
        let bar = ProgressBar::new(total_ms);
        bar.set_style(
            ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} ms ({eta})")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar.set_message(message);
        bar
    }))
}

/// Parses the `--expect` expressions and checks that every scene has their figures.
pub(crate) fn expectations(texts: &[String], scenes: &[&Scene]) -> Result<Vec<Expectation>> {
    let list = expect::parse_all(texts)?;
    for s in scenes {
        let shape = summary_shape(s);
        for e in &list {
            e.check(&shape)
                .with_context(|| format!("{}", s.path.display()))?;
        }
    }
    Ok(list)
}

/// Prints the failed expectations (`lines`) and returns exit code 3 if there are any.
pub(crate) fn expectation_code(lines: &[String]) -> Option<ExitCode> {
    for l in lines {
        eprintln!("expectation failed: {l}");
    }
    (!lines.is_empty()).then(|| ExitCode::from(3))
}

/// One finished run of `run` or `compare`: scene name, trace (for figures), summary.
type Finished = (String, Trace, Summary);

/// Loads the scenes and prints their setup warnings, runs them in parallel (each with its
/// own engine, into one recording, each under its own prefix when several), prints each
/// run's other warnings (its warning events), writes their CSVs and figures, reports;
/// returns the exit code.
fn run_scenes(paths: &[PathBuf], opts: &Options, stop: &AtomicBool) -> Result<ExitCode> {
    let scenes = paths
        .iter()
        .map(|p| Scene::load(p, &opts.run.set))
        .collect::<Result<Vec<_>, _>>()?;
    let expectations = expectations(&opts.run.expect, &scenes.iter().collect::<Vec<_>>())?;
    let name = scenes
        .iter()
        .map(|s| s.name.as_str())
        .collect::<Vec<_>>()
        .join("_vs_");
    if !(opts.spacing.is_finite() && opts.spacing >= 0.0) {
        bail!("--spacing: expected a distance ≥ 0 m, got {}", opts.spacing);
    }
    let recorder = Recorder::new(target(opts, &name), &format!("nullspace/{name}"))?
        .with_compare_view(compare_view(opts));
    if scenes.len() > 1 {
        announce(&recorder, &scenes, opts)?;
    }
    let setup = print_setup_warnings(&scenes, opts.run.duration);
    let jobs = jobs_of(&scenes, opts);
    let (results, failure) = run_jobs(&jobs, &setup, opts, &recorder, &name, stop)?;
    if results.len() > 1 {
        let summaries: Vec<Summary> = results.iter().map(|(_, _, s)| s.clone()).collect();
        let table = summary_table(&summaries);
        recorder.document(COMPARISON, &format!("```text\n{table}```\n"))?;
    }
    log_figure_documents(&recorder, &results)?;
    recorder.flush()?;
    if let Some(dir) = &opts.plot {
        if results.len() > 1 {
            let runs: Vec<(&str, &Trace)> =
                results.iter().map(|(n, t, _)| (n.as_str(), t)).collect();
            plot_compare(&runs, dir)?;
        } else {
            plot_run(&results[0].1, &results[0].0, dir)?;
        }
        outln!("figures written to {}", dir.display());
    }
    report(&results, &recorder, &expectations, failure)
}

/// The setup warnings of each scene ([`nullspace::scene::check`]: the model's, the engine's,
/// the start state's), printed at load, before any run starts; a scene whose check fails
/// has none here (its run stops with that error).
fn print_setup_warnings(scenes: &[Scene], duration: Option<f64>) -> Vec<Vec<String>> {
    scenes
        .iter()
        .map(|s| {
            let warnings = nullspace::scene::check(s, duration).unwrap_or_default();
            for w in &warnings {
                eprintln!("warning: {}: {w}", s.urdf.display());
            }
            warnings
        })
        .collect()
}

/// `warnings` without one occurrence of each of `setup` (printed already).
fn without_setup(warnings: &[String], setup: &[String]) -> Vec<String> {
    let mut left: Vec<&String> = setup.iter().collect();
    warnings
        .iter()
        .filter(|w| match left.iter().position(|s| s == w) {
            Some(i) => {
                left.swap_remove(i);
                false
            }
            None => true,
        })
        .cloned()
        .collect()
}

/// Each run's safety and clearance figures, when it has them, as the documents `safety` and
/// `clearance` (under the run's name when several).
fn log_figure_documents(recorder: &Recorder, results: &[Finished]) -> Result<()> {
    for (run, _, s) in results {
        let path = |doc: &str| match results.len() > 1 {
            true => format!("{run}/{doc}"),
            false => doc.to_string(),
        };
        if !s.safety.is_empty() {
            let md = nullspace::record::safety_markdown(&s.safety);
            recorder.document(&path("safety"), &md)?;
        }
        if !s.avoidance.is_empty() {
            let md = nullspace::record::rerun::clearance_markdown(&s.avoidance);
            recorder.document(&path("clearance"), &md)?;
        }
    }
    Ok(())
}

/// The runs of `scenes`: under the scene's name as prefix and `<csv>/<scene>.csv` when
/// several, at the root and `--csv` itself for one.
fn jobs_of<'a>(scenes: &'a [Scene], opts: &Options) -> Vec<Job<'a>> {
    let compare = scenes.len() > 1;
    scenes
        .iter()
        .map(|s| Job {
            scene: s,
            duration: opts.run.duration,
            prefix: if compare {
                s.name.clone()
            } else {
                String::new()
            },
            csv: opts.csv.as_ref().map(|csv| {
                if compare {
                    csv.join(format!("{}.csv", s.name))
                } else {
                    csv.clone()
                }
            }),
            keep_trace: opts.plot.is_some(),
        })
        .collect()
}

/// Runs `jobs` on `--jobs` threads with one progress bar; the finished runs in order, and
/// why one stopped early (an interruption before any other error). Each run's warnings but
/// its `setup` ones (printed at load) are printed after the runs.
fn run_jobs(
    jobs: &[Job<'_>],
    setup: &[Vec<String>],
    opts: &Options,
    recorder: &Recorder,
    name: &str,
    stop: &AtomicBool,
) -> Result<(Vec<Finished>, Option<RunError>)> {
    let total = jobs
        .iter()
        .map(|j| run_ms(j.scene, opts.run.duration))
        .sum();
    let progress = progress_bar(total, name.to_string());
    let threads = opts.jobs.unwrap_or_else(cores).min(jobs.len());
    // The recordings start in scene order, so the layout lists the runs as given.
    let recordings = jobs
        .iter()
        .map(|j| start_recording(j, recorder))
        .collect::<Result<Vec<_>, _>>()?;
    let items: Vec<_> = jobs.iter().zip(recordings).collect();
    let outcomes = parallel(threads, items, |(j, rec)| {
        run_recorded(j, rec, &progress, stop)
    })?;
    progress.finish();
    let mut results = Vec::new();
    let mut failure: Option<RunError> = None;
    for ((job, outcome), setup) in jobs.iter().zip(outcomes).zip(setup) {
        let out = outcome?;
        for w in &without_setup(&out.warnings, setup) {
            eprintln!("warning: {}: {w}", job.scene.urdf.display());
        }
        if let Some(e) = &out.recording_warning {
            eprintln!(
                "warning: {}: recording incomplete: {}",
                job.scene.path.display(),
                nullspace::error_chain(e)
            );
        }
        if let Some(e) = out.stopped {
            if !matches!(failure, Some(RunError::Interrupted { .. })) {
                failure = Some(e);
            }
        }
        results.push((job.scene.name.clone(), out.trace, out.summary));
    }
    Ok((results, failure))
}

/// Prints the summary table, the recording's command and the failed expectations; the
/// exit code: 130 interrupted, 1 a run failed, 3 an expectation failed, else 0.
fn report(
    results: &[Finished],
    recorder: &Recorder,
    expectations: &[Expectation],
    failure: Option<RunError>,
) -> Result<ExitCode> {
    let summaries: Vec<Summary> = results.iter().map(|(_, _, s)| s.clone()).collect();
    out!("{}", summary_table(&summaries));
    if let Some(cmd) = recorder.open_command() {
        outln!("recording: {cmd}");
    }
    let mut failed = Vec::new();
    for (n, _, s) in results {
        failed.extend(expect::failures(expectations, n, s)?);
    }
    match failure {
        None => Ok(expectation_code(&failed).unwrap_or(ExitCode::SUCCESS)),
        Some(e @ RunError::Interrupted { .. }) => {
            eprintln!("{e}; what was recorded so far is written");
            Ok(ExitCode::from(130))
        }
        Some(e) => {
            let line = nullspace::error_chain(&e);
            eprintln!("error: {line}; what was recorded so far is written");
            Ok(ExitCode::from(1))
        }
    }
}

/// `scene check`: loads each scene and builds its run as `run` would (the same `--set`,
/// `--duration` and `--expect`), without a step; prints `ok: FILE` and the warnings the run
/// would print, or the error `run` would stop with (`error: ...`, one line per bad file).
/// Exit code 1 if one scene fails, else 0.
fn check(paths: &[PathBuf], args: &RunArgs) -> ExitCode {
    let mut code = ExitCode::SUCCESS;
    for path in paths {
        match check_one(path, args) {
            Ok(warnings) => {
                for w in warnings {
                    eprintln!("{w}");
                }
                outln!("ok: {}", path.display());
            }
            Err(e) => {
                eprintln!("error: {e:#}");
                code = ExitCode::from(1);
            }
        }
    }
    code
}

/// The checks of `scene check` on one file: its warning lines, as `run` prints them.
fn check_one(path: &Path, args: &RunArgs) -> Result<Vec<String>> {
    let scene = Scene::load(path, &args.set)?;
    expectations(&args.expect, &[&scene])?;
    let warnings = nullspace::scene::check(&scene, args.duration)?;
    let urdf = scene.urdf.display();
    Ok(warnings
        .iter()
        .map(|w| format!("warning: {urdf}: {w}"))
        .collect())
}

/// `scene inspect`: the scene's geometry at t = 0.
fn inspect(path: &Path, set: &[String]) -> Result<ExitCode> {
    let scene = Scene::load(path, set)?;
    out!("{}", nullspace::scene::inspect(&scene)?);
    Ok(ExitCode::SUCCESS)
}

fn list(dir: &Path) -> Result<()> {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("{}: cannot list", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    entries.sort();
    if entries.is_empty() {
        bail!("{}: no scene files", dir.display());
    }
    let width = entries
        .iter()
        .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().chars().count()))
        .max()
        .unwrap_or(0);
    for p in entries {
        let description = nullspace::scene::read_toml(&p)
            .ok()
            .and_then(|(_, v)| {
                v.get("description")
                    .and_then(|d| d.as_str())
                    .map(str::to_string)
            })
            .unwrap_or_else(|| "(unreadable)".into());
        let name = p
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        outln!("{name:width$}  {description}");
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        let _ = ctrlc::set_handler(move || {
            if stop.swap(true, Ordering::SeqCst) {
                // A second Ctrl-C: leave at once.
                std::process::exit(130);
            }
        });
    }
    let result = match cli.command {
        None => run_scenes(&[PathBuf::from(DEFAULT_SCENE)], &Options::default(), &stop),
        Some(Command::Run { scene, opts }) => run_scenes(&[scene], &opts, &stop),
        Some(Command::Compare { scenes, opts }) => run_scenes(&scenes, &opts, &stop),
        Some(Command::Sweep(args)) => sweep_cmd::sweep(&args, &stop),
        Some(Command::SweepMerge(args)) => sweep_cmd::merge(&args),
        Some(Command::Check { scenes, run }) => Ok(check(&scenes, &run)),
        Some(Command::Inspect { scene, set }) => inspect(&scene, &set),
        Some(Command::List { dir }) => list(&dir).map(|()| ExitCode::SUCCESS),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}
