//! A small figure model (panels of lines over time, a shared legend, shaded intervals) and
//! its rendering to PNG with plotters' bitmap backend and the bundled font.

use std::error::Error;
use std::path::{Path, PathBuf};

use plotters::chart::MeshStyle;
use plotters::coord::ranged1d::Ranged;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::canvas::{font, Canvas};
use super::decimate::decimate;
use super::PlotError;

/// Size of a figure with one or two panels (pixels, width × height).
pub const FIGURE_SIZE: (u32, u32) = (1000, 600);
/// Size of a figure of small multiples (more than two panels).
pub const SMALL_MULTIPLES_SIZE: (u32, u32) = (1200, 900);
/// Most points drawn per line (see [`decimate`]).
pub const MAX_POINTS: usize = 2000;

/// Family name handed to plotters (the canvas draws every text with DejaVu Sans).
pub(super) const FAMILY: &str = "sans-serif";

/// Colours for joints, tasks or runs (the "tab10" palette).
pub(super) const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Colour number `i` of the palette (cycling).
pub(super) fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

const SHADE: RGBAColor = RGBAColor(255, 170, 60, 0.22);

/// One line of a panel: a decimated series, drawn solid or dashed.
pub(super) struct Line {
    pub color: RGBColor,
    pub dashed: bool,
    pub segments: Vec<Vec<(f64, f64)>>,
}

impl Line {
    /// Decimates `(t, y)` to at most [`MAX_POINTS`] points.
    pub fn new(t: &[f64], y: &[f64], color: RGBColor, dashed: bool) -> Self {
        Self {
            color,
            dashed,
            segments: decimate(t, y, MAX_POINTS),
        }
    }
}

/// One chart: lines over time with a y-axis description (quantity and unit).
pub(super) struct Panel {
    pub caption: Option<String>,
    pub y_desc: String,
    pub log_y: bool,
    pub lines: Vec<Line>,
}

impl Panel {
    pub fn new(y_desc: impl Into<String>) -> Self {
        Self {
            caption: None,
            y_desc: y_desc.into(),
            log_y: false,
            lines: Vec::new(),
        }
    }

    pub fn caption(mut self, caption: impl Into<String>) -> Self {
        self.caption = Some(caption.into());
        self
    }

    pub fn log(mut self) -> Self {
        self.log_y = true;
        self
    }
}

/// How a legend entry is drawn.
#[derive(Clone, Copy)]
pub(super) enum Mark {
    Solid,
    Dashed,
    Patch,
}

/// One legend entry.
pub(super) struct Entry {
    pub label: String,
    pub color: RGBAColor,
    pub mark: Mark,
}

impl Entry {
    pub fn line(label: impl Into<String>, color: RGBColor) -> Self {
        Self {
            label: label.into(),
            color: color.to_rgba(),
            mark: Mark::Solid,
        }
    }

    pub fn dashed(label: impl Into<String>, color: RGBColor) -> Self {
        Self {
            label: label.into(),
            color: color.to_rgba(),
            mark: Mark::Dashed,
        }
    }
}

/// A figure: a title, panels (one column with relative heights, or a grid), one legend on
/// the right, and time intervals shaded in every panel (contact).
pub(super) struct Figure {
    pub file: String,
    pub title: String,
    pub panels: Vec<Panel>,
    /// Columns of the panel grid; with one column, `heights` gives relative panel heights.
    pub cols: usize,
    pub heights: Vec<u32>,
    pub legend: Vec<Entry>,
    pub shade: Vec<(f64, f64)>,
    pub shade_label: String,
    pub t_range: (f64, f64),
}

impl Figure {
    pub fn new(file: &str, title: String, t_range: (f64, f64)) -> Self {
        Self {
            file: file.to_string(),
            title,
            panels: Vec::new(),
            cols: 1,
            heights: Vec::new(),
            legend: Vec::new(),
            shade: Vec::new(),
            shade_label: String::new(),
            t_range,
        }
    }

    /// Pixel size: [`FIGURE_SIZE`] for one or two panels, [`SMALL_MULTIPLES_SIZE`] otherwise.
    pub fn size(&self) -> (u32, u32) {
        if self.panels.len() > 2 {
            SMALL_MULTIPLES_SIZE
        } else {
            FIGURE_SIZE
        }
    }

    /// Renders the figure and writes it as `dir/file` (PNG, RGB 8 bit).
    pub fn write(&self, dir: &Path) -> Result<PathBuf, PlotError> {
        let (w, h) = self.size();
        let mut buf = vec![255u8; w as usize * h as usize * 3];
        self.draw(&mut buf).map_err(|e| PlotError::Draw {
            figure: self.file.clone(),
            message: e.to_string(),
        })?;
        let path = dir.join(&self.file);
        write_png(&path, w, h, &buf)?;
        Ok(path)
    }

    fn draw(&self, buf: &mut [u8]) -> Result<(), Box<dyn Error>> {
        let (w, _) = self.size();
        let font = font().ok_or("the embedded font does not parse")?;
        let root = Canvas::new(buf, self.size(), font).into_drawing_area();
        root.fill(&WHITE)?;
        let root = root.titled(&self.title, (FAMILY, 22))?;

        let mut legend = Vec::with_capacity(self.legend.len() + 1);
        legend.extend(
            self.legend
                .iter()
                .map(|e| (e.label.as_str(), e.color, e.mark)),
        );
        if !self.shade.is_empty() {
            legend.push((self.shade_label.as_str(), SHADE, Mark::Patch));
        }
        let longest = legend
            .iter()
            .map(|e| e.0.chars().count())
            .max()
            .unwrap_or(0);
        let legend_w = (52 + 9 * longest as i32).clamp(110, 320);
        let (main, strip) = root.split_horizontally(w as i32 - legend_w);

        let areas = if self.cols <= 1 {
            let (_, mh) = main.dim_in_pixel();
            let weights: Vec<u32> = (0..self.panels.len())
                .map(|i| self.heights.get(i).copied().unwrap_or(1).max(1))
                .collect();
            let total: u32 = weights.iter().sum();
            let mut acc = 0;
            let mut breaks = Vec::new();
            for wt in weights.iter().take(weights.len().saturating_sub(1)) {
                acc += wt;
                breaks.push((mh as u64 * acc as u64 / total.max(1) as u64) as i32);
            }
            main.split_by_breakpoints::<i32, i32, _, _>([], breaks)
        } else {
            let rows = self.panels.len().div_ceil(self.cols);
            main.split_evenly((rows, self.cols))
        };
        for (panel, area) in self.panels.iter().zip(areas.iter()) {
            self.draw_panel(panel, area)?;
        }
        draw_legend(&strip, &legend)?;
        root.present()?;
        Ok(())
    }

    fn draw_panel(
        &self,
        p: &Panel,
        area: &DrawingArea<Canvas<'_>, Shift>,
    ) -> Result<(), Box<dyn Error>> {
        let (x0, x1) = self.t_range;
        let axis = YAxis::fit(p);
        let mut builder = ChartBuilder::on(area);
        builder
            .margin(8)
            .margin_right(18)
            .x_label_area_size(42)
            .y_label_area_size(78);
        if let Some(c) = &p.caption {
            builder.caption(c, (FAMILY, 16));
        }
        let mut chart = builder.build_cartesian_2d(x0..x1, axis.lo..axis.hi)?;
        let log = axis.log;
        let (x_span, y_span) = (x1 - x0, axis.hi - axis.lo);
        let y_fmt = move |v: &f64| if log { log_tick(*v) } else { tick(*v, y_span) };
        let x_fmt = move |v: &f64| tick(*v, x_span);
        let mut mesh = chart.configure_mesh();
        mesh.x_desc("t (s)")
            .y_desc(p.y_desc.as_str())
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt);
        house_mesh(&mut mesh);
        // About one label per 45 px of height and 70 px of width.
        let (w, h) = area.dim_in_pixel();
        let y_labels = (h as usize / 45).clamp(3, 10);
        mesh.x_labels((w as usize / 70).clamp(4, 12));
        mesh.y_labels(if log {
            ((axis.hi - axis.lo) as usize + 1).min(2 * y_labels)
        } else {
            y_labels
        });
        mesh.draw()?;
        for &(a, b) in &self.shade {
            let (a, b) = (a.max(x0), b.min(x1));
            if b > a {
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(a, axis.lo), (b, axis.hi)],
                    SHADE.filled(),
                )))?;
            }
        }
        for line in &p.lines {
            let style = line.color.stroke_width(2);
            for seg in &line.segments {
                let pts = seg.iter().map(|&(t, v)| (t, axis.map(v)));
                if line.dashed {
                    chart.draw_series(DashedLineSeries::new(pts, 7, 5, style))?;
                } else {
                    chart.draw_series(LineSeries::new(pts, style))?;
                }
            }
        }
        Ok(())
    }
}

/// The house style of a chart's grid: label and description fonts, grid colours, one light
/// line between bold ones.
pub(super) fn house_mesh<X: Ranged, Y: Ranged, DB: DrawingBackend>(
    mesh: &mut MeshStyle<'_, '_, X, Y, DB>,
) {
    mesh.label_style((FAMILY, 14))
        .axis_desc_style((FAMILY, 15))
        .bold_line_style(RGBColor(215, 215, 215))
        .light_line_style(RGBColor(242, 242, 242))
        .max_light_lines(1);
}

/// Values beyond ±`LIMIT` (a diverged run) are drawn at ±`LIMIT`, keeping axis arithmetic
/// finite.
const LIMIT: f64 = 1e100;

/// The y-axis of a panel: a padded linear range, or whole decades of `log10 y`.
struct YAxis {
    lo: f64,
    hi: f64,
    log: bool,
}

impl YAxis {
    fn fit(p: &Panel) -> Self {
        let values = || {
            p.lines.iter().flat_map(|l| {
                l.segments
                    .iter()
                    .flatten()
                    .map(|&(_, v)| v.clamp(-LIMIT, LIMIT))
            })
        };
        if p.log_y {
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for v in values().filter(|v| *v > 0.0) {
                lo = lo.min(v);
                hi = hi.max(v);
            }
            if hi.is_finite() {
                // Values at or below the floor (zeros included) are drawn on the floor.
                let lo = lo.max(hi * 1e-12).max(1.0 / LIMIT);
                let a = lo.log10().floor();
                let b = hi.log10().ceil().max(a + 1.0);
                return Self {
                    lo: a,
                    hi: b,
                    log: true,
                };
            }
        }
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in values() {
            lo = lo.min(v);
            hi = hi.max(v);
        }
        if !(lo.is_finite() && hi.is_finite()) {
            return Self {
                lo: -1.0,
                hi: 1.0,
                log: false,
            };
        }
        // A constant (or nearly constant) series gets a range of ±5 % around it, at least
        // ±1e-12, so that plotters always has a proper interval.
        let (span, scale) = (hi - lo, hi.abs().max(lo.abs()));
        let pad = if span > (1e-9 * scale).max(1e-12) {
            0.05 * span
        } else if scale > 0.0 {
            (0.05 * scale).max(1e-12)
        } else {
            1.0
        };
        Self {
            lo: lo - pad,
            hi: hi + pad,
            log: false,
        }
    }

    fn map(&self, v: f64) -> f64 {
        let v = v.clamp(-LIMIT, LIMIT);
        if self.log {
            v.max(10f64.powf(self.lo)).log10()
        } else {
            v
        }
    }
}

/// A tick label on an axis spanning `span`: short, no trailing zeros, exponent form for very
/// large or small values, "0" for rounding noise around zero; with the digits that tell
/// apart two ticks `span / 50` apart (plotters puts at most about 20 on an axis), so that an
/// axis over a narrow range (2.4e-5 to 2.6e-5 m) does not repeat one label.
///
/// ```text
/// tick(2.42e-5, 2.2e-6) = "2.42e-5"   tick(0.035, 0.04) = "0.035"   tick(20.0, 100.0) = "20"
/// ```
pub(super) fn tick(v: f64, span: f64) -> String {
    let a = v.abs();
    if a < 1e-9 * span || a < 1e-300 {
        return "0".into();
    }
    let step = (span / 50.0).max(1e-300);
    let trim = |s: &str| -> String {
        match s.contains('.') {
            true => s.trim_end_matches('0').trim_end_matches('.').into(),
            false => s.into(),
        }
    };
    if !(1e-3..1e5).contains(&a) {
        // Mantissa decimals d resolve the step: 10^(⌊log₁₀ a⌋ − d) ≤ step.
        let decimals = (a.log10().floor() - step.log10()).ceil().clamp(1.0, 6.0) as usize;
        let s = format!("{v:.decimals$e}");
        return match s.split_once('e') {
            Some((m, e)) => format!("{}e{e}", trim(m)),
            None => s,
        };
    }
    let decimals = (-step.log10()).ceil().clamp(0.0, 9.0) as usize;
    let s = trim(&format!("{v:.decimals$}"));
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

/// A tick label on a log10 axis: `10ᵏ` at whole decades, the value otherwise.
pub(super) fn log_tick(v: f64) -> String {
    if (v - v.round()).abs() < 1e-6 {
        const SUP: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
        let k = v.round() as i64;
        let mut s = String::from("10");
        if k < 0 {
            s.push('⁻');
        }
        for d in k.unsigned_abs().to_string().chars() {
            s.push(SUP[d.to_digit(10).unwrap_or(0) as usize]);
        }
        s
    } else {
        format!("{:.1e}", 10f64.powf(v))
    }
}

pub(super) fn draw_legend(
    area: &DrawingArea<Canvas<'_>, Shift>,
    entries: &[(&str, RGBAColor, Mark)],
) -> Result<(), Box<dyn Error>> {
    let font = (FAMILY, 15)
        .into_font()
        .color(&BLACK)
        .pos(Pos::new(HPos::Left, VPos::Center));
    for (i, &(label, color, mark)) in entries.iter().enumerate() {
        let (x, y) = (4, 24 + 24 * i as i32);
        match mark {
            Mark::Solid => {
                area.draw(&PathElement::new(
                    [(x, y), (x + 32, y)],
                    color.stroke_width(3),
                ))?;
            }
            Mark::Dashed => {
                for (a, b) in [(0, 9), (14, 23), (28, 32)] {
                    area.draw(&PathElement::new(
                        [(x + a, y), (x + b, y)],
                        color.stroke_width(3),
                    ))?;
                }
            }
            Mark::Patch => {
                area.draw(&Rectangle::new(
                    [(x, y - 8), (x + 32, y + 8)],
                    color.filled(),
                ))?;
            }
        }
        area.draw(&Text::new(label.to_string(), (x + 40, y), font.clone()))?;
    }
    Ok(())
}

pub(super) fn write_png(path: &Path, w: u32, h: u32, rgb: &[u8]) -> Result<(), PlotError> {
    let io = |source| PlotError::Io {
        path: path.to_path_buf(),
        source,
    };
    let encode = |e: png::EncodingError| match e {
        png::EncodingError::IoError(source) => io(source),
        other => PlotError::Encode {
            path: path.to_path_buf(),
            message: other.to_string(),
        },
    };
    let mut bytes = Vec::new();
    let mut enc = png::Encoder::new(&mut bytes, w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header().map_err(encode)?;
    writer.write_image_data(rgb).map_err(encode)?;
    writer.finish().map_err(encode)?;
    std::fs::write(path, &bytes).map_err(io)
}

#[cfg(test)]
mod tests {
    use super::tick;

    /// Ticks a fiftieth of the span apart have distinct labels, in both forms; round values
    /// stay short.
    #[test]
    fn ticks_tell_neighbours_apart() {
        for (lo, span) in [
            (2.4e-5, 2.2e-6),
            (0.035, 0.04),
            (0.0, 100.0),
            (1234.5, 0.02),
        ] {
            let labels: Vec<String> = (0..=50)
                .map(|i| tick(lo + span * i as f64 / 50.0, span))
                .collect();
            for w in labels.windows(2) {
                assert_ne!(w[0], w[1], "{labels:?}");
            }
        }
        assert_eq!(tick(2.42e-5, 2.2e-6), "2.42e-5");
        assert_eq!(tick(20.0, 100.0), "20");
        assert_eq!(tick(0.035, 0.04), "0.035");
        assert_eq!(tick(1e-15, 1.0), "0");
    }
}
