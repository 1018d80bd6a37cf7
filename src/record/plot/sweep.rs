//! The figure of a sweep: figures of the runs (y, one panel each) against a varied value
//! (x), one line with markers per combination of the other varied values.

use std::error::Error;
use std::path::Path;

use plotters::prelude::*;

use super::canvas::{font, Canvas};
use super::figure::{
    color, draw_legend, house_mesh, log_tick, tick, write_png, Mark, FAMILY, FIGURE_SIZE,
};
use super::PlotError;

/// One line of a sweep panel: `(x, y)` points in x order, and its legend label.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepSeries {
    /// Legend label (the other varied values; empty for a one-axis sweep).
    pub label: String,
    /// The runs' points.
    pub points: Vec<(f64, f64)>,
}

/// One panel: a figure of the runs on the y-axis.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepPanel {
    /// The y-axis description (quantity and unit).
    pub y_desc: String,
    /// Draw `log10 y` (positive values only).
    pub log_y: bool,
    /// One line per combination of the other varied values.
    pub series: Vec<SweepSeries>,
}

/// The figure of a sweep, written as the PNG `path`: `panels` stacked, sharing the x-axis
/// `x_desc` (`log10 x` when `log_x`), in the house style of the run figures.
pub fn plot_sweep(
    path: &Path,
    title: &str,
    x_desc: &str,
    log_x: bool,
    panels: &[SweepPanel],
) -> Result<(), PlotError> {
    let (w, h) = (FIGURE_SIZE.0, FIGURE_SIZE.1.max(300 * panels.len() as u32));
    let mut buf = vec![255u8; w as usize * h as usize * 3];
    draw(&mut buf, (w, h), title, x_desc, log_x, panels).map_err(|e| PlotError::Draw {
        figure: path.display().to_string(),
        message: e.to_string(),
    })?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        super::create_dir(dir)?;
    }
    write_png(path, w, h, &buf)
}

/// `v` on an axis: `log10 v` on a log axis (non-positive values dropped).
fn map(v: f64, log: bool) -> Option<f64> {
    match log {
        true if v > 0.0 => Some(v.log10()),
        true => None,
        false => v.is_finite().then_some(v),
    }
}

/// A tick label on a log10 axis by its value, `10^v`, in two significant digits (1.6, 25,
/// 400): the varied values of a log range fall between whole decades.
fn log_label(v: f64) -> String {
    let x = 10f64.powf(v);
    let digits = (1 - x.log10().floor() as i32).max(0) as usize;
    let s = format!("{x:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// A padded range of `values`.
fn range(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    if log {
        return (lo.floor(), hi.ceil().max(lo.floor() + 1.0));
    }
    let pad = if hi > lo {
        0.06 * (hi - lo)
    } else {
        0.5 * hi.abs().max(1e-12)
    };
    (lo - pad, hi + pad)
}

fn draw(
    buf: &mut [u8],
    size: (u32, u32),
    title: &str,
    x_desc: &str,
    log_x: bool,
    panels: &[SweepPanel],
) -> Result<(), Box<dyn Error>> {
    let font = font().ok_or("the embedded font does not parse")?;
    let root = Canvas::new(buf, size, font).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, (FAMILY, 22))?;
    let labels: Vec<&str> = panels
        .first()
        .map(|p| p.series.iter().map(|s| s.label.as_str()).collect())
        .unwrap_or_default();
    let with_legend = labels.iter().any(|l| !l.is_empty());
    let longest = labels.iter().map(|l| l.chars().count()).max().unwrap_or(0);
    let legend_w = if with_legend {
        (52 + 9 * longest as i32).clamp(110, 360)
    } else {
        0
    };
    let (main, strip) = root.split_horizontally(size.0 as i32 - legend_w);
    let xs = || {
        panels
            .iter()
            .flat_map(|p| &p.series)
            .flat_map(|s| &s.points)
    };
    let x_range = range(xs().filter_map(|&(x, _)| map(x, log_x)), log_x);
    for (p, area) in panels
        .iter()
        .zip(main.split_evenly((panels.len().max(1), 1)).iter())
    {
        draw_panel(p, area, x_desc, log_x, x_range)?;
    }
    if with_legend {
        let entries: Vec<(&str, RGBAColor, Mark)> = labels
            .iter()
            .enumerate()
            .map(|(i, l)| (*l, color(i).to_rgba(), Mark::Solid))
            .collect();
        draw_legend(&strip, &entries)?;
    }
    root.present()?;
    Ok(())
}

fn draw_panel(
    p: &SweepPanel,
    area: &DrawingArea<Canvas<'_>, plotters::coord::Shift>,
    x_desc: &str,
    log_x: bool,
    (x0, x1): (f64, f64),
) -> Result<(), Box<dyn Error>> {
    let pts = |s: &SweepSeries| -> Vec<(f64, f64)> {
        s.points
            .iter()
            .filter_map(|&(x, y)| Some((map(x, log_x)?, map(y, p.log_y)?)))
            .collect()
    };
    let (y0, y1) = range(p.series.iter().flat_map(&pts).map(|(_, y)| y), p.log_y);
    let mut chart = ChartBuilder::on(area)
        .margin(8)
        .margin_right(18)
        .x_label_area_size(42)
        .y_label_area_size(78)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    let (log_y, x_span, y_span) = (p.log_y, x1 - x0, y1 - y0);
    let x_fmt = move |v: &f64| {
        if log_x {
            log_label(*v)
        } else {
            tick(*v, x_span)
        }
    };
    let y_fmt = move |v: &f64| {
        if log_y {
            log_tick(*v)
        } else {
            tick(*v, y_span)
        }
    };
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(x_desc)
        .y_desc(p.y_desc.as_str())
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt);
    house_mesh(&mut mesh);
    mesh.draw()?;
    for (i, s) in p.series.iter().enumerate() {
        let c = color(i);
        let points = pts(s);
        chart.draw_series(LineSeries::new(points.iter().copied(), c.stroke_width(2)))?;
        chart.draw_series(points.iter().map(|&q| Circle::new(q, 4, c.filled())))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn log_labels_have_two_significant_digits() {
        let l = |x: f64| super::log_label(x.log10());
        assert_eq!(
            [l(1.585), l(15.85), l(1000.0), l(0.01585), l(2.0)],
            ["1.6", "16", "1000", "0.016", "2"]
        );
    }
}
