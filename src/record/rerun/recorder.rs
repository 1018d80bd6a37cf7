//! [`Recorder`]: one recording stream (file, spawned viewer or remote viewer), shared by the
//! runs it records, and the viewer layout of those runs.

use std::sync::Mutex;
use std::time::Duration;

use rerun::RecordingStreamBuilder;

use super::layout::{self, CompareView, RunView};
use super::run::{RunRecorder, RunStyle};
use super::{hulls, RecordError, RecordTarget, RunSpec, DEFAULT_CONNECT, LIVE_PERIOD};

/// One recording stream, shareable by several runs.
pub struct Recorder {
    stream: Option<rerun::RecordingStream>,
    target: RecordTarget,
    /// The runs announced or started, in order (the order gives each its colour and place).
    runs: Mutex<Runs>,
    /// How often runs send what they buffered; `None`: once, when they finish.
    send_period: Option<Duration>,
    /// How a comparison places its runs in the 3-D view.
    view: CompareView,
}

/// The runs of a recording, as the layout needs them.
#[derive(Default)]
struct Runs {
    /// Every run announced or started, in order.
    views: Vec<RunView>,
    /// Whether each of them has started (a prefix records one run).
    started: Vec<bool>,
    /// Whether the layout changed since it was last sent.
    changed: bool,
}

impl Runs {
    /// Registers `view` (if new); returns its index.
    fn register(&mut self, view: RunView) -> usize {
        match self.views.iter().position(|v| v.prefix == view.prefix) {
            Some(i) => i,
            None => {
                self.views.push(view);
                self.started.push(false);
                self.changed = true;
                self.views.len() - 1
            }
        }
    }
}

impl Recorder {
    /// Opens the recording `app_id` on `target`.
    pub fn new(target: RecordTarget, app_id: &str) -> Result<Self, RecordError> {
        let builder = RecordingStreamBuilder::new(
            rerun::ApplicationId::try_new(app_id).map_err(|e| RecordError::AppId(e.to_string()))?,
        );
        let stream = match &target {
            RecordTarget::None => None,
            RecordTarget::File(path) => {
                if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                    std::fs::create_dir_all(dir).map_err(|source| RecordError::Io {
                        path: dir.to_path_buf(),
                        source,
                    })?;
                }
                Some(builder.save(path)?)
            }
            RecordTarget::Spawn => {
                let opts = rerun::SpawnOptions {
                    extra_args: vec!["--bind".into(), "127.0.0.1".into()],
                    wait_for_bind: true,
                    ..Default::default()
                };
                Some(builder.spawn_opts(&opts)?)
            }
            RecordTarget::Connect(addr) => Some(builder.connect_grpc_opts(connect_url(addr))?),
        };
        if let Some(s) = &stream {
            s.set_log_time_enabled(false);
            s.set_log_tick_enabled(false);
        }
        let send_period = match target {
            RecordTarget::Spawn | RecordTarget::Connect(_) => Some(LIVE_PERIOD),
            RecordTarget::File(_) | RecordTarget::None => None,
        };
        Ok(Self {
            stream,
            target,
            runs: Mutex::new(Runs::default()),
            send_period,
            view: CompareView::default(),
        })
    }

    /// Places the runs of a comparison side by side or overlaid (default: side by side).
    pub fn with_compare_view(mut self, view: CompareView) -> Self {
        self.view = view;
        self
    }

    /// Sets how often runs send what they buffered (wall time; `None`: once, when a run
    /// finishes). Defaults: [`LIVE_PERIOD`] for a viewer, `None` for a file.
    pub fn with_send_period(mut self, period: Option<Duration>) -> Self {
        self.send_period = period;
        self
    }

    /// Where this recording goes.
    pub fn target(&self) -> &RecordTarget {
        &self.target
    }

    /// The shell command that opens the recording, for a file target.
    pub fn open_command(&self) -> Option<String> {
        match &self.target {
            RecordTarget::File(p) => Some(format!("rerun {}", p.display())),
            _ => None,
        }
    }

    /// Announces the runs this recording will hold, before any of them starts, and sends the
    /// viewer layout for all of them now, ahead of their data: a viewer opening the file then
    /// finds the layout before the data (one that meets the data first builds an automatic
    /// layout of its own). Runs started without being announced are added to the layout
    /// when they start.
    pub fn announce(&self, specs: &[RunSpec<'_>]) -> Result<(), RecordError> {
        {
            let mut runs = self.runs.lock().map_err(|_| RecordError::Poisoned)?;
            for spec in specs {
                runs.register(run_view(spec));
            }
        }
        self.send_layout()
    }

    /// Starts recording one run: logs the robot geometry, the obstacles and the scene text.
    /// Each run of a recording needs its own prefix (an error otherwise). A run with a prefix
    /// is one of a comparison: it gets its colour in every view and its place in the 3-D
    /// view (its index among the runs, [`Recorder::with_compare_view`]).
    pub fn run(&self, spec: &RunSpec<'_>) -> Result<RunRecorder, RecordError> {
        let Some(stream) = self.stream.clone() else {
            return Ok(RunRecorder::disabled());
        };
        let view = run_view(spec);
        let index = {
            let mut runs = self.runs.lock().map_err(|_| RecordError::Poisoned)?;
            let i = runs.register(view.clone());
            if runs.started[i] {
                return Err(RecordError::DuplicatePrefix(view.prefix));
            }
            runs.started[i] = true;
            i
        };
        self.send_layout()?;
        let style = (!view.prefix.is_empty()).then(|| RunStyle {
            color: layout::run_color(index),
            offset: self.view.offset(index),
            label_height: match self.view {
                CompareView::Overlay => 1.3 + 0.08 * index as f64,
                CompareView::SideBySide { .. } => 1.3,
            },
        });
        RunRecorder::start(stream, self.send_period, spec, style)
    }

    /// Logs a document at the root of the recording (e.g. a comparison's summary table,
    /// [`COMPARISON`]), as Markdown.
    pub fn document(&self, rel: &str, markdown: &str) -> Result<(), RecordError> {
        if let Some(stream) = &self.stream {
            stream.log_static(rel, &rerun::TextDocument::from_markdown(markdown))?;
        }
        Ok(())
    }

    /// Sends the viewer layout for the runs so far, if it changed.
    fn send_layout(&self) -> Result<(), RecordError> {
        let Some(stream) = &self.stream else {
            return Ok(());
        };
        let mut runs = self.runs.lock().map_err(|_| RecordError::Poisoned)?;
        if runs.changed {
            layout::send(stream, &runs.views)?;
            runs.changed = false;
        }
        Ok(())
    }

    /// Sends the viewer layout (one view per group, overlaying every run) and blocks until
    /// everything logged so far has been written or sent. Call it once all runs finished.
    pub fn flush(&self) -> Result<(), RecordError> {
        self.send_layout()?;
        match &self.stream {
            Some(s) => s.flush_blocking().map_err(RecordError::Flush),
            None => Ok(()),
        }
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        // Best effort: an explicit `flush` reports errors.
        let _ = self.flush();
    }
}

/// What the layout needs of a run.
fn run_view(spec: &RunSpec<'_>) -> RunView {
    RunView {
        prefix: spec.prefix.trim_matches('/').to_string(),
        joints: spec.model.nv(),
        tasks: spec.tasks,
        series: spec.series,
        hulls: hulls::has_hulls(spec.model),
    }
}

/// `host:port` or a URL → the gRPC proxy URL of a viewer.
fn connect_url(addr: &str) -> String {
    let addr = addr.trim();
    if addr.is_empty() {
        format!("rerun+http://{DEFAULT_CONNECT}/proxy")
    } else if addr.contains("://") {
        addr.to_string()
    } else {
        format!("rerun+http://{addr}/proxy")
    }
}
