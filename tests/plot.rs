//! PNG figures of a run and of a comparison: written, valid, of the declared size, not blank;
//! decimation keeps spikes; bad input is an error, not a panic.

use std::fs::File;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

use nalgebra::{DVector, Vector3};
use nullspace::record::plot::{
    decimate, plot_compare, plot_run, PlotError, FIGURE_SIZE, MAX_POINTS, SMALL_MULTIPLES_SIZE,
};
use nullspace::record::{LimitStatus, StepRecord, TaskStatus, Trace};

const N: usize = 7;
/// The first seven colours of the palette (tab10), one per joint.
const JOINT_COLORS: [[u8; 3]; 7] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
];

/// A synthetic 20 s run at 1 kHz (20 001 rows) for 7 joints and `tasks` tasks: smooth joint
/// motion with an oscillation after 5.5 s, a contact from 8 s to 12 s, exponentially
/// decaying task errors that reach exactly 0, a singular dip of σ₃, one torque spike.
/// Without `contact`, no contact and no external torque.
fn synthetic(tasks: usize, scale: f64, contact: bool) -> Trace {
    let steps = 20_001;
    let mut trace = Trace::new(N, tasks, steps);
    let mut q = DVector::zeros(N);
    let mut qd = DVector::zeros(N);
    let mut tau = DVector::zeros(N);
    let mut tau_ext = DVector::zeros(N);
    let mut tau_msr = DVector::zeros(N);
    let mut status = vec![TaskStatus::default(); tasks];
    for s in 0..steps {
        let t = s as f64 * 1e-3;
        let contact = contact && (8.0..12.0).contains(&t);
        let bump = if contact {
            (std::f64::consts::PI * (t - 8.0) / 4.0).sin()
        } else {
            0.0
        };
        for i in 0..N {
            let fi = i as f64;
            let osc = if t > 5.5 {
                0.1 * (2.0 * std::f64::consts::PI * 9.0 * t).sin()
            } else {
                0.0
            };
            q[i] = scale * (0.3 * fi - 0.8 + 0.5 * (0.2 * t + fi).sin()) + osc;
            qd[i] = 0.1 * (0.2 * t + fi).cos();
            tau[i] = scale * 10.0 * (0.5 * t + fi).sin();
            tau_ext[i] = if i < 4 {
                scale * 6.0 * bump / (1.0 + fi)
            } else {
                0.0
            };
            tau_msr[i] = 0.9 * tau_ext[i];
        }
        if s == 7000 {
            tau[2] = 80.0; // one-sample spike
        }
        for (k, st) in status.iter_mut().enumerate() {
            let e = 0.1 * scale * (-(1.0 + k as f64) * t).exp();
            st.err = if e < 1e-9 { 0.0 } else { e };
            st.sigma = if k == 2 {
                0.005 + (t - 5.5).abs() * 0.1
            } else {
                0.5 + 0.1 * k as f64
            };
            st.lambda = if st.sigma < 0.01 { 0.2 } else { 0.0 };
        }
        let ee = Vector3::new(0.085 * t / 20.0, -0.39 + 0.3 * t / 20.0, 0.61);
        let ee_d = ee + Vector3::new(0.003, -0.002, 0.001) * bump * scale;
        let ang = 0.2 * bump;
        trace.push(&StepRecord {
            t,
            q: &q,
            qd: &qd,
            tau: &tau,
            tau_ext: &tau_ext,
            tau_msr: &tau_msr,
            ee,
            ee_d,
            ori_eta: (ang / 2.0).cos(),
            ori_eps: Vector3::new(0.0, 0.6, 0.8) * (ang / 2.0).sin(),
            tasks: &status,
            contact_force: Vector3::new(1000.0 * 0.008 * bump, 0.0, 0.0),
            contact_active: contact,
            measured: None,
            extra: &[],
            limits: None,
        });
    }
    trace
}

fn out_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("plot")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// A decoded PNG: width, height, RGB pixels.
struct Image {
    w: u32,
    h: u32,
    rgb: Vec<[u8; 3]>,
}

/// Checks the PNG signature and IHDR by hand, then decodes the pixels with `png`.
fn read_png(path: &Path) -> Image {
    let mut head = [0u8; 24];
    File::open(path)
        .and_then(|mut f| f.read_exact(&mut head))
        .expect("PNG header");
    assert_eq!(&head[..8], b"\x89PNG\r\n\x1a\n", "{path:?}: signature");
    assert_eq!(&head[12..16], b"IHDR", "{path:?}: first chunk");
    let w = u32::from_be_bytes([head[16], head[17], head[18], head[19]]);
    let h = u32::from_be_bytes([head[20], head[21], head[22], head[23]]);
    let dec = png::Decoder::new(BufReader::new(File::open(path).expect("open")));
    let mut reader = dec.read_info().expect("PNG info");
    let mut buf = vec![0; reader.output_buffer_size().expect("buffer size")];
    let info = reader.next_frame(&mut buf).expect("PNG decodes");
    assert_eq!((info.width, info.height), (w, h));
    assert_eq!(info.color_type, png::ColorType::Rgb);
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    let rgb = buf[..info.buffer_size()]
        .chunks_exact(3)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    Image { w, h, rgb }
}

impl Image {
    /// Fraction of pixels that are not white.
    fn ink(&self) -> f64 {
        let n = self.rgb.iter().filter(|p| **p != [255, 255, 255]).count();
        n as f64 / self.rgb.len() as f64
    }

    /// Pixels exactly of colour `c` (line interiors keep the exact series colour).
    fn count(&self, c: [u8; 3]) -> usize {
        self.rgb.iter().filter(|p| **p == c).count()
    }

    /// Pixels that are clearly coloured (not grey, not white): data, not axes or text.
    fn colored(&self) -> usize {
        self.rgb
            .iter()
            .filter(|p| {
                let (lo, hi) = (p.iter().min().unwrap_or(&0), p.iter().max().unwrap_or(&0));
                hi - lo > 60
            })
            .count()
    }
}

/// Shade of the contact intervals over white: (255, 170, 60) at alpha 0.22.
const SHADE_ON_WHITE: [u8; 3] = [255, 236, 212];

impl Image {
    /// Pixels within ±2 of colour `c` per channel.
    fn near(&self, c: [u8; 3]) -> usize {
        self.rgb
            .iter()
            .filter(|p| p.iter().zip(c).all(|(a, b)| a.abs_diff(b) <= 2))
            .count()
    }

    /// Dark pixels (text, axes) in rows `rows`.
    fn dark_in_rows(&self, rows: std::ops::Range<u32>) -> usize {
        let w = self.w as usize;
        self.rgb[rows.start as usize * w..rows.end as usize * w]
            .iter()
            .filter(|p| p.iter().map(|&v| u32::from(v)).sum::<u32>() < 300)
            .count()
    }
}

fn names(paths: &[PathBuf]) -> Vec<String> {
    paths
        .iter()
        .map(|p| {
            p.file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned()
        })
        .collect()
}

#[test]
fn run_figures_are_valid_non_blank_pngs_of_the_declared_size() {
    let trace = synthetic(3, 1.0, true);
    let dir = out_dir("run");
    let paths = plot_run(&trace, "synthetic trace (test data)", &dir).expect("plots written");
    assert_eq!(
        names(&paths),
        [
            "joint_positions.png",
            "task_errors.png",
            "joint_torques.png",
            "external_torques.png",
            "position_error.png",
            "orientation_error.png",
            "contact_force.png",
            "singular_values.png",
        ]
    );
    for p in &paths {
        assert!(p.starts_with(&dir) && p.is_file(), "{p:?} written in dir");
        let img = read_png(p);
        assert_eq!((img.w, img.h), FIGURE_SIZE, "{p:?} size");
        // Axes, labels, and lines: a real figure has a few percent of ink, a blank one 0.
        let ink = img.ink();
        assert!(ink > 0.02 && ink < 0.6, "{p:?}: ink fraction {ink}");
        assert!(
            img.colored() > 2000,
            "{p:?}: {} coloured pixels",
            img.colored()
        );
        // The title is drawn with the embedded font: dark glyph pixels in the top band.
        assert!(
            img.dark_in_rows(0..30) > 150,
            "{p:?}: title pixels {}",
            img.dark_in_rows(0..30)
        );
        // Contact from 8 s to 12 s of 20 s is shaded: a fifth of the plot width in the
        // chart (about 150 px × 400 px), and a legend patch.
        assert!(
            img.near(SHADE_ON_WHITE) > 20_000,
            "{p:?}: shaded {}",
            img.near(SHADE_ON_WHITE)
        );
        let kb = std::fs::metadata(p).map(|m| m.len()).unwrap_or(0) / 1024;
        eprintln!(
            "{p:?}: ink {ink:.3}, coloured {}, title {}, shaded {}, {kb} KB",
            img.colored(),
            img.dark_in_rows(0..30),
            img.near(SHADE_ON_WHITE)
        );
    }
    // Every joint's line (and legend sample) is drawn in its own colour.
    let joints = read_png(&paths[0]);
    for c in JOINT_COLORS {
        assert!(joints.count(c) > 200, "colour {c:?}: {}", joints.count(c));
    }
}

#[test]
fn no_contact_no_shading() {
    let trace = synthetic(3, 1.0, false);
    let dir = out_dir("no_contact");
    let paths = plot_run(&trace, "no contact", &dir).expect("plots written");
    for p in &paths {
        let img = read_png(p);
        assert_eq!(img.near(SHADE_ON_WHITE), 0, "{p:?}");
        assert!(
            img.colored() > 1000,
            "{p:?}: {} coloured pixels",
            img.colored()
        );
    }
}

#[test]
fn compare_figures_overlay_runs_with_different_task_counts() {
    let a = synthetic(3, 1.0, true);
    let b = synthetic(2, 0.7, true);
    let dir = out_dir("compare");
    let paths = plot_compare(&[("case A", &a), ("case B", &b)], &dir).expect("plots written");
    assert_eq!(
        names(&paths),
        [
            "compare_position_error.png",
            "compare_orientation_error.png",
            "compare_external_torques.png",
            "compare_contact_force.png",
            "compare_joint_positions.png",
            "compare_task_errors.png",
        ]
    );
    let sizes = [
        FIGURE_SIZE,
        SMALL_MULTIPLES_SIZE,
        SMALL_MULTIPLES_SIZE,
        FIGURE_SIZE,
        SMALL_MULTIPLES_SIZE,
        SMALL_MULTIPLES_SIZE,
    ];
    for (p, size) in paths.iter().zip(sizes) {
        let img = read_png(p);
        assert_eq!((img.w, img.h), size, "{p:?} size");
        let ink = img.ink();
        assert!(ink > 0.02 && ink < 0.6, "{p:?}: ink fraction {ink}");
        // Both runs drawn: colours 1 and 2 of the palette.
        for c in &JOINT_COLORS[..2] {
            assert!(img.count(*c) > 100, "{p:?}: colour {c:?} {}", img.count(*c));
        }
    }
}

#[test]
fn decimation_bounds_points_and_keeps_spikes() {
    let n = 20_001;
    let t: Vec<f64> = (0..n).map(|i| i as f64 * 1e-3).collect();
    let mut y: Vec<f64> = t.iter().map(|t| (3.0 * t).sin()).collect();
    y[7000] = 80.0;
    y[12345] = -55.0;
    let segs = decimate(&t, &y, MAX_POINTS);
    assert_eq!(segs.len(), 1);
    let pts = &segs[0];
    assert!(pts.len() <= MAX_POINTS, "{} points", pts.len());
    assert!(pts.len() >= MAX_POINTS - 2, "{} points", pts.len());
    // Spikes kept exactly, with their times.
    assert!(pts.contains(&(t[7000], 80.0)));
    assert!(pts.contains(&(t[12345], -55.0)));
    // Points are samples of the input, in time order.
    assert!(pts.windows(2).all(|w| w[0].0 < w[1].0));
    assert!(pts.iter().all(|&(ti, yi)| {
        let i = (ti * 1e3).round() as usize;
        t[i] == ti && y[i] == yi
    }));
    // Extremes of the whole series preserved.
    let max = pts.iter().map(|p| p.1).fold(f64::MIN, f64::max);
    let min = pts.iter().map(|p| p.1).fold(f64::MAX, f64::min);
    assert_eq!((max, min), (80.0, -55.0));

    // Short series untouched; non-finite values split the line.
    let y2 = [1.0, 2.0, f64::NAN, 3.0, f64::INFINITY, f64::NAN, 4.0, 5.0];
    let t2: Vec<f64> = (0..y2.len()).map(|i| i as f64).collect();
    let segs = decimate(&t2, &y2, MAX_POINTS);
    assert_eq!(
        segs,
        vec![
            vec![(0.0, 1.0), (1.0, 2.0)],
            vec![(3.0, 3.0)],
            vec![(6.0, 4.0), (7.0, 5.0)]
        ]
    );
    assert!(decimate(&[], &[], MAX_POINTS).is_empty());
}

#[test]
fn bad_input_is_an_error() {
    let empty = Trace::new(N, 3, 0);
    let dir = out_dir("errors");
    assert!(matches!(
        plot_run(&empty, "empty", &dir),
        Err(PlotError::EmptyTrace(ref s)) if s == "empty"
    ));
    assert!(matches!(plot_compare(&[], &dir), Err(PlotError::NoRuns)));
    let one = synthetic(1, 1.0, true);
    assert!(matches!(
        plot_compare(&[("full", &one), ("none", &empty)], &dir),
        Err(PlotError::EmptyTrace(ref s)) if s == "none"
    ));
    // The output directory cannot be created: a file is in the way.
    std::fs::create_dir_all(&dir).expect("dir");
    let file = dir.join("not_a_dir");
    std::fs::write(&file, b"x").expect("file");
    let err = plot_run(&one, "io", &file.join("sub")).expect_err("I/O error");
    assert!(matches!(err, PlotError::Io { .. }), "{err}");
}

#[test]
fn a_single_row_and_constant_columns_still_plot() {
    let mut trace = Trace::new(N, 2, 1);
    let z = DVector::zeros(N);
    trace.push(&StepRecord {
        t: 0.0,
        q: &z,
        qd: &z,
        tau: &z,
        tau_ext: &z,
        tau_msr: &z,
        ee: Vector3::zeros(),
        ee_d: Vector3::zeros(),
        ori_eta: 1.0,
        ori_eps: Vector3::zeros(),
        tasks: &[TaskStatus::default(); 2],
        contact_force: Vector3::zeros(),
        contact_active: true,
        measured: None,
        extra: &[],
        limits: None,
    });
    let dir = out_dir("single");
    let paths = plot_run(&trace, "", &dir).expect("plots written");
    for p in &paths {
        assert_eq!(read_png(p).w, FIGURE_SIZE.0);
    }
}

#[test]
fn extreme_values_do_not_panic() {
    // A diverged run: huge, tiny, infinite and NaN values.
    let mut trace = Trace::new(N, 3, 100);
    for s in 0..100 {
        let sign = if s % 2 == 0 { 1.0 } else { -1.0 };
        let huge = DVector::from_element(N, sign * 1e308);
        let tiny = DVector::from_element(N, 1e-300 * (1.0 + s as f64));
        let nan = DVector::from_element(N, f64::NAN);
        let inf = DVector::from_element(N, f64::INFINITY);
        trace.push(&StepRecord {
            t: s as f64 * 1e-3,
            q: &tiny,
            qd: &inf,
            tau: &huge,
            tau_ext: &nan,
            tau_msr: &inf,
            ee: Vector3::new(1e308, -1e308, 0.0),
            ee_d: Vector3::new(-1e308, 1e308, f64::NAN),
            ori_eta: f64::NAN,
            ori_eps: Vector3::new(f64::INFINITY, 1e-310, 0.0),
            tasks: &[
                TaskStatus {
                    err: f64::INFINITY,
                    sigma: 0.0,
                    lambda: f64::NAN,
                },
                TaskStatus {
                    err: 1e-320,
                    sigma: 1e300,
                    lambda: -1.0,
                },
                TaskStatus {
                    err: sign * 1e308,
                    sigma: -1.0,
                    lambda: 1e308,
                },
            ],
            contact_force: Vector3::new(1e308, 1e308, 1e308),
            contact_active: s % 3 == 0,
            measured: None,
            extra: &[],
            limits: None,
        });
    }
    let dir = out_dir("extreme");
    let paths = plot_run(&trace, "diverged", &dir).expect("plots written");
    assert_eq!(paths.len(), 8);
    let paths = plot_compare(&[("diverged", &trace)], &dir).expect("plots written");
    assert_eq!(paths.len(), 6);
}

/// A run with `[controller.limits]` adds `compare_limits.png` (joints held, task scales);
/// runs without those columns are left out of it.
#[test]
fn compare_adds_the_limits_figure_when_a_run_has_limits() {
    let plain = synthetic(2, 1.0, false);
    let bounded = bounded_trace(2_001, |_, t| {
        let held = usize::from(t > 0.5);
        let scale = if held == 1 {
            0.5 + 0.4 * (9.0 * t).sin()
        } else {
            1.0
        };
        (held, [1.0, scale])
    });
    let dir = out_dir("compare_limits");
    let paths = plot_compare(&[("bounded", &bounded), ("plain", &plain)], &dir).unwrap();
    let written = names(&paths);
    assert_eq!(
        written.last().map(String::as_str),
        Some("compare_limits.png")
    );
    let img = read_png(paths.last().unwrap());
    assert!(img.colored() > 1000, "{} coloured pixels", img.colored());
    let none = plot_compare(&[("plain", &plain)], &out_dir("compare_no_limits")).unwrap();
    assert!(!names(&none).contains(&"compare_limits.png".to_string()));
}

/// `scene run --plot` of a run with `[controller.limits]` adds `limits.png` (joints held and
/// infeasible steps, task scales) after the other figures; a run without bounds has none.
#[test]
fn a_run_with_limits_adds_the_limits_figure() {
    let bounded = bounded_trace(2_001, |_, t| {
        let held = if t > 0.5 { 2 } else { 0 };
        (held, [1.0, if held > 0 { 0.3 } else { 1.0 }])
    });
    let paths = plot_run(&bounded, "bounded", &out_dir("run_limits")).unwrap();
    let written = names(&paths);
    assert_eq!(written.last().map(String::as_str), Some("limits.png"));
    let img = read_png(paths.last().unwrap());
    assert!(img.colored() > 1000, "{} coloured pixels", img.colored());
    let plain = synthetic(2, 1.0, false);
    let none = plot_run(&plain, "plain", &out_dir("run_no_limits")).unwrap();
    assert!(!names(&none).contains(&"limits.png".to_string()));
}

/// One-sample spikes of `limits_active` (0 → 1 → 0 within a pixel column, as
/// `case2_engine_msr_limits` has at 13.4 s) are drawn inside their panel: no pixel of the
/// series' colour in the title band above the panels or in the lower panel (the task
/// scales, in other colours). Plotters' mitred wide paths drew thin lines of it across both.
#[test]
fn a_spike_stays_inside_its_panel() {
    let trace = bounded_trace(25_001, |s, _| {
        let spike = [13_400, 14_500, 14_650, 14_700].contains(&s) || (14_800..16_000).contains(&s);
        (usize::from(spike), [1.0, 1.0])
    });
    let paths = plot_run(&trace, "spikes", &out_dir("run_spikes")).unwrap();
    let img = read_png(paths.last().unwrap());
    let blue = [31, 119, 180];
    let near_in_rows = |rows: std::ops::Range<u32>| {
        let w = img.w as usize;
        img.rgb[rows.start as usize * w..rows.end as usize * w]
            .iter()
            .filter(|p| p.iter().zip(blue).all(|(a, b)| a.abs_diff(b) <= 40))
            .count()
    };
    assert!(
        near_in_rows(img.h / 5..img.h / 2) > 100,
        "the series is drawn"
    );
    assert_eq!(near_in_rows(0..30), 0, "in the title band");
    assert_eq!(
        near_in_rows(img.h * 11 / 20..img.h),
        0,
        "in the lower panel"
    );
}

/// A trace of two tasks with the bounds' columns, `steps` rows at 1 ms: row `s` at `t` has
/// `step(s, t) = (joints held, the tasks' scales)`.
fn bounded_trace(steps: usize, step: impl Fn(usize, f64) -> (usize, [f64; 2])) -> Trace {
    let mut trace = Trace::with_limits(N, 2, steps, true);
    let (q, status) = (DVector::zeros(N), vec![TaskStatus::default(); 2]);
    for s in 0..steps {
        let t = s as f64 * 1e-3;
        let (held, scales) = step(s, t);
        trace_step(&mut trace, t, &q, &status, held, &scales);
    }
    trace
}

fn trace_step(
    trace: &mut Trace,
    t: f64,
    q: &DVector<f64>,
    status: &[TaskStatus],
    active: usize,
    scales: &[f64],
) {
    trace.push(&StepRecord {
        t,
        q,
        qd: q,
        tau: q,
        tau_ext: q,
        tau_msr: q,
        ee: Vector3::zeros(),
        ee_d: Vector3::zeros(),
        ori_eta: 1.0,
        ori_eps: Vector3::zeros(),
        tasks: status,
        contact_force: Vector3::zeros(),
        contact_active: false,
        measured: None,
        extra: &[],
        limits: Some(LimitStatus {
            active,
            infeasible: false,
            scales,
        }),
    });
}
