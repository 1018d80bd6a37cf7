//! Reducing a long series to a drawable number of points without losing its spikes.

use std::ops::Range;

/// Reduces the series `(t[i], y[i])` to at most about `max_points` points per figure line.
///
/// Non-finite points break the line: the result is one polyline per run of finite points.
/// Each run is cut into buckets of consecutive samples and every bucket contributes its
/// minimum and its maximum, in time order, so a one-sample spike survives decimation and the
/// envelope of an oscillation is kept. A run no longer than its share of `max_points` is
/// returned unchanged. Runs get shares of `max_points` proportional to their lengths (at
/// least two points each), so a series without gaps yields at most `max_points` points.
pub fn decimate(t: &[f64], y: &[f64], max_points: usize) -> Vec<Vec<(f64, f64)>> {
    let n = t.len().min(y.len());
    let finite = |i: usize| t[i].is_finite() && y[i].is_finite();
    let mut runs: Vec<Range<usize>> = Vec::new();
    let mut start = None;
    for i in 0..n {
        if finite(i) {
            start.get_or_insert(i);
        } else if let Some(s) = start.take() {
            runs.push(s..i);
        }
    }
    if let Some(s) = start {
        runs.push(s..n);
    }
    let total: usize = runs.iter().map(|r| r.len()).sum();
    let max_points = max_points.max(2);
    runs.into_iter()
        .map(|r| {
            let budget = (max_points * r.len() / total.max(1)).max(2);
            min_max_buckets(&t[r.clone()], &y[r], budget)
        })
        .collect()
}

/// Min/max per bucket of a run of finite points; at most `budget` points.
fn min_max_buckets(t: &[f64], y: &[f64], budget: usize) -> Vec<(f64, f64)> {
    let n = t.len();
    if n <= budget {
        return t.iter().copied().zip(y.iter().copied()).collect();
    }
    let buckets = (budget / 2).max(1);
    let mut out = Vec::with_capacity(2 * buckets);
    for b in 0..buckets {
        let (lo, hi) = (b * n / buckets, (b + 1) * n / buckets);
        if lo >= hi {
            continue;
        }
        let (mut imin, mut imax) = (lo, lo);
        for i in lo..hi {
            if y[i] < y[imin] {
                imin = i;
            }
            if y[i] > y[imax] {
                imax = i;
            }
        }
        let (first, second) = if imin <= imax {
            (imin, imax)
        } else {
            (imax, imin)
        };
        out.push((t[first], y[first]));
        if second != first {
            out.push((t[second], y[second]));
        }
    }
    out
}
