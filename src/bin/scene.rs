//! `scene`: run the paper's scenes (and yours) and compare them.
//!
//! `scene` alone runs the default scene; `scene run FILE.toml`, `scene compare A.toml B.toml`,
//! `scene list`. See the README for every flag.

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
    plot_compare, plot_run, summary_table, CsvWriter, Event, RecordTarget, Recorder, Snapshot,
    StepRecord, Summary, Trace,
};
use nullspace::scene::{
    recorded_obstacles, run_spec, run_with, RecordSink, RunError, RunOptions, RunSink, Scene,
};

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
    /// Simulate this many seconds instead of the scene's duration.
    #[arg(long, value_name = "S")]
    duration: Option<f64>,
    /// Override a scene field, e.g. `--set controller.kind=torque_level`, `--set tasks.0.kp=50`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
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

/// The CSV file of a run, written step by step.
type CsvFile = CsvWriter<std::io::BufWriter<std::fs::File>>;

/// Feeds the recorder, the CSV file and the progress bar while a run goes: every step is
/// written as it comes, nothing is kept.
struct Sink {
    rec: RecordSink,
    bar: Option<ProgressBar>,
    csv: Option<CsvFile>,
    csv_error: Option<std::io::Error>,
}

impl RunSink for Sink {
    fn snapshot(&mut self, snapshot: &Snapshot, trace: &Trace) {
        self.rec.snapshot(snapshot, trace);
    }
    fn event(&mut self, event: &Event) {
        self.rec.event(event);
    }
    fn step(&mut self, step: &StepRecord<'_>) {
        self.rec.step(step);
        if let (Some(csv), None) = (self.csv.as_mut(), &self.csv_error) {
            if let Err(e) = csv.push(step) {
                self.csv_error = Some(e);
            }
        }
    }
    fn progress(&mut self, t: f64) {
        if let Some(bar) = &self.bar {
            bar.set_position((t * 1000.0) as u64);
        }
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
            let duration = opts.duration.unwrap_or(s.file.duration);
            run_spec(s, &s.name, o, duration)
        })
        .collect();
    recorder.announce(&specs).context("recording")?;
    Ok(())
}

/// Runs one scene into `recorder` under `prefix`, streaming its CSV to `csv`; returns its
/// outcome (the trace only when `keep_trace`, for the figures).
fn run_one(
    scene: &Scene,
    opts: &Options,
    recorder: &Recorder,
    prefix: &str,
    csv: Option<&Path>,
    stop: &AtomicBool,
) -> Result<(Trace, Summary, Option<RunError>)> {
    let duration = opts.duration.unwrap_or(scene.file.duration);
    let dt = scene.file.engine.dt;
    let steps = if duration.is_finite() && duration > 0.0 {
        (duration / dt).round() as usize
    } else {
        0
    };
    let obstacles = recorded_obstacles(scene);
    let spec = run_spec(scene, prefix, &obstacles, duration);
    let rec = recorder
        .run(&spec)
        .with_context(|| format!("{}: recording", scene.path.display()))?
        .streaming(steps);
    let csv_file = match csv {
        Some(path) => Some(create_csv(scene, path)?),
        None => None,
    };
    let bar = std::io::stdout().is_terminal().then(|| {
        let bar = ProgressBar::new((duration * 1000.0) as u64);
        bar.set_style(
            ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} ms ({eta})")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar.set_message(scene.name.clone());
        bar
    });
    let mut sink = Sink {
        rec: RecordSink::new(rec),
        bar,
        csv: csv_file,
        csv_error: None,
    };
    let options = RunOptions {
        keep_trace: opts.plot.is_some(),
    };
    let outcome = match run_with(scene, opts.duration, &mut sink, stop, options) {
        Ok(o) => o,
        Err(e) => {
            // Nothing ran: no CSV file, as before a run.
            if let (Some(path), Some(file)) = (csv, sink.csv.take()) {
                drop(file);
                let _ = std::fs::remove_file(path);
            }
            return Err(e.into());
        }
    };
    if let Some(bar) = &sink.bar {
        bar.finish_and_clear();
    }
    if let Some(e) = sink.rec.finish(&outcome.trace) {
        eprintln!(
            "warning: {}: recording incomplete: {e}",
            scene.path.display()
        );
    }
    if let (Some(path), Some(file)) = (csv, sink.csv.take()) {
        let written = match sink.csv_error.take() {
            Some(e) => Err(e),
            None => file.finish().map(drop),
        };
        written.with_context(|| format!("{}: write failed", path.display()))?;
    }
    Ok((outcome.trace, outcome.summary, outcome.stopped))
}

/// Creates the CSV file of `scene` at `path` (and its folder) and writes the header.
fn create_csv(scene: &Scene, path: &Path) -> Result<CsvFile> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("{}", dir.display()))?;
    }
    let file = std::fs::File::create(path)
        .with_context(|| format!("{}: cannot create", path.display()))?;
    CsvWriter::new(
        std::io::BufWriter::new(file),
        scene.model.nv(),
        scene.controller.tasks.len(),
    )
    .with_context(|| format!("{}: write failed", path.display()))
}

/// Loads, runs, records and reports; returns the exit code.
fn run_scenes(paths: &[PathBuf], opts: &Options, stop: &AtomicBool) -> Result<ExitCode> {
    let scenes = paths
        .iter()
        .map(|p| Scene::load(p, &opts.set))
        .collect::<Result<Vec<_>, _>>()?;
    for s in &scenes {
        for w in &s.model.warnings {
            eprintln!("warning: {}: {w}", s.urdf.display());
        }
    }
    let compare = scenes.len() > 1;
    let name = if compare {
        scenes
            .iter()
            .map(|s| s.name.as_str())
            .collect::<Vec<_>>()
            .join("_vs_")
    } else {
        scenes[0].name.clone()
    };
    if !(opts.spacing.is_finite() && opts.spacing >= 0.0) {
        bail!("--spacing: expected a distance ≥ 0 m, got {}", opts.spacing);
    }
    let recorder = Recorder::new(target(opts, &name), &format!("nullspace/{name}"))?
        .with_compare_view(compare_view(opts));
    if compare {
        announce(&recorder, &scenes, opts)?;
    }
    let mut results = Vec::new();
    let mut failure: Option<RunError> = None;
    for s in &scenes {
        let prefix = if compare { s.name.as_str() } else { "" };
        let csv = opts.csv.as_ref().map(|csv| {
            if compare {
                csv.join(format!("{}.csv", s.name))
            } else {
                csv.clone()
            }
        });
        let (trace, summary, stopped) = run_one(s, opts, &recorder, prefix, csv.as_deref(), stop)?;
        let interrupted = matches!(stopped, Some(RunError::Interrupted { .. }));
        results.push((s.name.clone(), trace, summary));
        if let Some(e) = stopped {
            failure = Some(e);
            if interrupted {
                break;
            }
        }
    }
    let summaries: Vec<Summary> = results.iter().map(|(_, _, s)| s.clone()).collect();
    let table = summary_table(&summaries);
    if compare {
        recorder.document(COMPARISON, &format!("```text\n{table}```\n"))?;
    }
    recorder.flush()?;
    if let Some(dir) = &opts.plot {
        if compare {
            let runs: Vec<(&str, &Trace)> =
                results.iter().map(|(n, t, _)| (n.as_str(), t)).collect();
            plot_compare(&runs, dir)?;
        } else {
            plot_run(&results[0].1, &results[0].0, dir)?;
        }
        println!("figures written to {}", dir.display());
    }
    print!("{table}");
    if let Some(cmd) = recorder.open_command() {
        println!("recording: {cmd}");
    }
    match failure {
        None => Ok(ExitCode::SUCCESS),
        Some(e @ RunError::Interrupted { .. }) => {
            eprintln!("{e}; what was recorded so far is written");
            Ok(ExitCode::from(130))
        }
        Some(e) => {
            eprintln!("error: {e}; what was recorded so far is written");
            Ok(ExitCode::from(1))
        }
    }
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
        println!("{name:width$}  {description}");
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
