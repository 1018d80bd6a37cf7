//! `scene sweep` and `scene sweep-merge`: the command-line side of [`nullspace::sweep`].

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;

use anyhow::{bail, Context, Result};
use clap::Args;
use nullspace::record::{RecordTarget, Recorder};
use nullspace::scene::{summary_shape, Scene};
use nullspace::sweep::{
    figure::{self, is_figure_name},
    job::run_ms,
    merge as merge_tables, missing_runs,
    plot::write_plot,
    print_table,
    report::sorted_rows,
    run_all, Axis, Combine, Expectation, Plan, Point, Row, Shard, SummaryTable, SweepRun,
};

use super::out::{out, outln};
use super::{cores, expectation_code, expectations, progress_bar, RunArgs};

/// `scene sweep`.
#[derive(Args, Debug)]
pub struct SweepArgs {
    /// Scene file.
    scene: PathBuf,
    /// A varied field: `KEY=V1,V2,...` (TOML values), `KEY=start:stop:count` or
    /// `KEY=log:start:stop:count`; the keys of `--set`. Repeatable.
    #[arg(long = "vary", value_name = "KEY=VALUES", required = true)]
    vary: Vec<String>,
    /// Run every combination of the varied values (the default).
    #[arg(long, conflicts_with = "zip")]
    grid: bool,
    /// Run value i of every varied field together (all of one length).
    #[arg(long)]
    zip: bool,
    /// Runs at the same time (default: the number of cores).
    #[arg(long, value_name = "N")]
    jobs: Option<usize>,
    /// Output folder (default `sweep/<scene>`, `sweep/<scene>/shard-I-of-N` with `--shard`).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Write each run's CSV as `DIR/runs/run_NNNN.csv`.
    #[arg(long)]
    csv: bool,
    /// Record runs into one recording, overlaid as `compare` does: `best:K` re-runs the K
    /// best by `--sort` after the sweep; `all` records every run.
    #[arg(long, value_name = "best:K|all")]
    record: Option<String>,
    /// The recording file (default `DIR/<scene>.rrd`).
    #[arg(long, value_name = "FILE.rrd")]
    save: Option<PathBuf>,
    /// Sort the printed table by this figure, smallest first (and pick `best:K` by it;
    /// default tool_err_max).
    #[arg(long, value_name = "FIGURE")]
    sort: Option<String>,
    /// Run only the I-th of N disjoint slices of the runs (1 ≤ I ≤ N).
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,
    /// Draw the sweep: `--plot-y` figures against the first varied value, as this PNG.
    #[arg(long, value_name = "FILE.png")]
    plot: Option<PathBuf>,
    /// A figure for `--plot` (repeatable; default the sort figure).
    #[arg(long = "plot-y", value_name = "FIGURE")]
    plot_y: Vec<String>,
    #[command(flatten)]
    run: RunArgs,
}

/// `scene sweep-merge`.
#[derive(Args, Debug)]
pub struct MergeArgs {
    /// Output folders of the shards (each with a `summary.csv`).
    #[arg(num_args = 1.., required = true)]
    dirs: Vec<PathBuf>,
    /// Folder for the merged `summary.csv`.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Sort the printed table by this figure.
    #[arg(long, value_name = "FIGURE")]
    sort: Option<String>,
}

/// What `--record` asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Record {
    None,
    All,
    Best(usize),
}

fn parse_record(arg: Option<&str>) -> Result<Record> {
    match arg {
        None => Ok(Record::None),
        Some("all") => Ok(Record::All),
        Some(a) => match a.strip_prefix("best:").map(str::parse::<usize>) {
            Some(Ok(k)) if k > 0 => Ok(Record::Best(k)),
            _ => bail!("--record {a} (from the command line): expected best:K (K ≥ 1) or all"),
        },
    }
}

fn check_figure(flag: &str, name: &str) -> Result<()> {
    if !is_figure_name(name) {
        bail!(
            "{flag} {name} (from the command line): unknown figure (figures: {})",
            nullspace::sweep::figure::figure_names()
        );
    }
    Ok(())
}

/// Checks `--sort`, `--plot-y` and every `--vary` value against the scene `base` (loaded
/// with the fixed `--set`), before anything runs.
fn check_against(a: &SweepArgs, plan: &Plan, sort: &str, base: &Scene) -> Result<()> {
    let shape = summary_shape(base);
    let at = || format!("{}", base.path.display());
    for (flag, name) in
        std::iter::once(("--sort", sort)).chain(a.plot_y.iter().map(|y| ("--plot-y", y.as_str())))
    {
        figure::check_figure(flag, name, &shape).with_context(at)?;
    }
    plan.check(&a.scene, &a.run.set)?;
    Ok(())
}

/// What a sweep's arguments resolve to, checked before anything runs.
struct Setup {
    plan: Plan,
    sort: String,
    record: Record,
    shard: Option<Shard>,
    base: Scene,
    expectations: Vec<Expectation>,
    out: PathBuf,
    rrd: PathBuf,
    app: String,
}

impl Setup {
    /// Parses and checks every argument and loads the scene with the fixed `--set`.
    fn new(a: &SweepArgs) -> Result<Self> {
        let axes = a
            .vary
            .iter()
            .map(|v| Axis::parse(v))
            .collect::<Result<Vec<_>, _>>()?;
        let plan = Plan::new(axes, if a.zip { Combine::Zip } else { Combine::Grid })?;
        let sort = a.sort.clone().unwrap_or_else(|| "tool_err_max".into());
        check_figure("--sort", &sort)?;
        for y in &a.plot_y {
            check_figure("--plot-y", y)?;
        }
        let record = parse_record(a.record.as_deref())?;
        let shard = a.shard.as_deref().map(Shard::parse).transpose()?;
        let base = Scene::load(&a.scene, &a.run.set)?;
        let expectations = expectations(&a.run.expect, &[&base])?;
        check_against(a, &plan, &sort, &base)?;
        let out = a.out.clone().unwrap_or_else(|| {
            let dir = Path::new("sweep").join(&base.name);
            match shard {
                Some(s) => dir.join(format!("shard-{}-of-{}", s.index, s.count)),
                None => dir,
            }
        });
        let rrd = a
            .save
            .clone()
            .unwrap_or_else(|| out.join(format!("{}.rrd", base.name)));
        let app = format!("nullspace/{}_sweep", base.name);
        Ok(Self {
            plan,
            sort,
            record,
            shard,
            base,
            expectations,
            out,
            rrd,
            app,
        })
    }
}

/// Runs the sweep; returns the exit code (1 if a run failed, 3 if an expectation did, 130
/// when interrupted).
pub fn sweep(a: &SweepArgs, stop: &AtomicBool) -> Result<ExitCode> {
    let s = Setup::new(a)?;
    let points = s
        .shard
        .map_or(&s.plan.points[..], |sh| sh.select(&s.plan.points));
    let target = match s.record {
        Record::All => RecordTarget::File(s.rrd.clone()),
        _ => RecordTarget::None,
    };
    let recorder = Recorder::new(target, &s.app)?;
    let run = SweepRun {
        scene: &a.scene,
        sets: &a.run.set,
        plan: &s.plan,
        duration: a.run.duration,
        csv_dir: a.csv.then(|| s.out.join("runs")),
        record: s.record == Record::All,
        expectations: &s.expectations,
        run_ms: run_ms(&s.base, a.run.duration),
    };
    let jobs = a.jobs.unwrap_or_else(cores);
    let rows = run_rows(&run, points, jobs, &recorder, stop, &s.base.name)?;
    print_warnings(&rows, &s.base);
    recorder.flush()?;
    let keys: Vec<String> = s.plan.axes.iter().map(|x| x.key.clone()).collect();
    let table = SummaryTable::of(&keys, &rows);
    let summary = s.out.join("summary.csv");
    table.write(&summary)?;
    out!("{}", print_table(&table, Some(&s.sort))?);
    outln!("summary: {}", summary.display());
    match s.record {
        Record::Best(k) => record_best(&run, &table, &s, k, jobs, stop)?,
        Record::All => outln!("recording: rerun {}", s.rrd.display()),
        Record::None => {}
    }
    if let Some(png) = &a.plot {
        let ys = if a.plot_y.is_empty() {
            vec![s.sort.clone()]
        } else {
            a.plot_y.clone()
        };
        let title = format!("{}: sweep of {}", s.base.name, keys.join(", "));
        write_plot(png, &title, &table, &keys, &ys)?;
        outln!("figure: {}", png.display());
    }
    Ok(exit_code(&rows, stop))
}

/// Prints each distinct warning of the runs (their warning events) once, with how many runs
/// had it when not all did.
fn print_warnings(rows: &[Row], base: &Scene) {
    let mut seen: Vec<(&str, usize)> = Vec::new();
    for w in rows.iter().flat_map(|r| &r.warnings) {
        match seen.iter_mut().find(|(s, _)| *s == w.as_str()) {
            Some((_, count)) => *count += 1,
            None => seen.push((w, 1)),
        }
    }
    for (w, count) in seen {
        let runs = if count == rows.len() {
            String::new()
        } else {
            format!(" ({count} of {} runs)", rows.len())
        };
        eprintln!("warning: {}: {w}{runs}", base.urdf.display());
    }
}

/// Runs `points` with an overall progress bar.
fn run_rows(
    run: &SweepRun<'_>,
    points: &[Point],
    jobs: usize,
    recorder: &Recorder,
    stop: &AtomicBool,
    name: &str,
) -> Result<Vec<Row>> {
    let total = run.run_ms * points.len() as u64;
    let progress = progress_bar(total, format!("{name}: {} runs", points.len()));
    let rows = run_all(run, points, jobs, recorder, &progress, stop)?;
    progress.finish();
    Ok(rows)
}

/// Re-runs the `k` best runs of `table` by the sort figure into one recording.
fn record_best(
    run: &SweepRun<'_>,
    table: &SummaryTable,
    s: &Setup,
    k: usize,
    jobs: usize,
    stop: &AtomicBool,
) -> Result<()> {
    let err = table.column(nullspace::sweep::table::ERROR);
    let best: Vec<Point> = sorted_rows(table, Some(&s.sort))?
        .into_iter()
        .filter(|&i| err.is_none_or(|e| table.rows[i][e].is_empty()))
        .take(k)
        .filter_map(|i| table.rows[i][0].parse::<usize>().ok())
        .filter_map(|r| run.plan.points.get(r).cloned())
        .collect();
    if best.is_empty() {
        eprintln!("warning: no run finished: nothing to record");
        return Ok(());
    }
    let recorder = Recorder::new(RecordTarget::File(s.rrd.clone()), &s.app)?;
    let again = SweepRun {
        csv_dir: None,
        record: true,
        expectations: &[],
        ..run.clone()
    };
    let rows = run_rows(&again, &best, jobs, &recorder, stop, "recording")?;
    recorder.flush()?;
    for r in rows.iter().filter(|r| r.error.is_some()) {
        eprintln!(
            "warning: re-run {}: {}",
            r.run,
            r.error.as_deref().unwrap_or("")
        );
    }
    outln!(
        "recording of the {} best by {}: rerun {}",
        best.len(),
        s.sort,
        s.rrd.display()
    );
    Ok(())
}

/// 130 when interrupted, 1 if a run failed, 3 if an expectation failed, else 0.
fn exit_code(rows: &[Row], stop: &AtomicBool) -> ExitCode {
    if stop.load(std::sync::atomic::Ordering::Relaxed) {
        eprintln!("interrupted; the rows so far are written");
        return ExitCode::from(130);
    }
    let failed = rows.iter().filter(|r| r.error.is_some()).count();
    if failed > 0 {
        eprintln!(
            "error: {failed} of {} runs failed (see the table)",
            rows.len()
        );
        return ExitCode::from(1);
    }
    let lines: Vec<String> = rows.iter().flat_map(|r| r.failed.clone()).collect();
    expectation_code(&lines).unwrap_or(ExitCode::SUCCESS)
}

/// Merges the shards' tables into `--out/summary.csv` and prints it.
pub fn merge(a: &MergeArgs) -> Result<ExitCode> {
    if let Some(s) = &a.sort {
        check_figure("--sort", s)?;
    }
    let tables = a
        .dirs
        .iter()
        .map(|d| SummaryTable::read(&d.join("summary.csv")))
        .collect::<Result<Vec<_>, _>>()?;
    let merged = merge_tables(&tables)?;
    let missing = missing_runs(&merged);
    if !missing.is_empty() {
        eprintln!("warning: runs missing from every table: {missing:?}");
    }
    let path = a.out.join("summary.csv");
    merged
        .write(&path)
        .with_context(|| "sweep-merge".to_string())?;
    out!("{}", print_table(&merged, a.sort.as_deref())?);
    outln!("summary: {} ({} runs)", path.display(), merged.rows.len());
    Ok(ExitCode::SUCCESS)
}
