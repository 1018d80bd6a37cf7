//! The decimated tool paths (`world/tool_path/*`): every `⌈N/TOOL_PATH_VERTICES⌉`-th of the
//! `N` control steps and the last, from a whole trace or built step by step.

use super::TOOL_PATH_VERTICES;
use crate::record::Trace;

/// The tool paths of a whole trace: every `⌈N/TOOL_PATH_VERTICES⌉`-th row and the last.
pub(super) fn trace_tool_paths(trace: &Trace, c: [usize; 6]) -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
    let mut path = ToolPath::new(trace.len());
    for i in 0..trace.len() {
        let r = trace.row(i);
        path.push(tool_points(r, c));
    }
    path.finish()
}

/// The actual and desired tool points of a trace row.
pub(super) fn tool_points(r: &[f64], c: [usize; 6]) -> ([f32; 3], [f32; 3]) {
    (
        [r[c[0]] as f32, r[c[1]] as f32, r[c[2]] as f32],
        [r[c[3]] as f32, r[c[4]] as f32, r[c[5]] as f32],
    )
}

/// The decimated tool paths, built step by step: rows `0, s, 2s, …` and the last, with
/// `s = ⌈expected/TOOL_PATH_VERTICES⌉` (so `expected` rows give exactly the vertices of the
/// whole trace). More rows than expected double `s` whenever the vertices reach twice
/// [`TOOL_PATH_VERTICES`], dropping every other vertex: bounded memory.
pub(super) struct ToolPath {
    stride: usize,
    rows: usize,
    actual: Vec<[f32; 3]>,
    desired: Vec<[f32; 3]>,
    last: Option<([f32; 3], [f32; 3])>,
}

impl ToolPath {
    pub(super) fn new(expected: usize) -> Self {
        let stride = expected.div_ceil(TOOL_PATH_VERTICES).max(1);
        let cap = expected.div_ceil(stride).min(2 * TOOL_PATH_VERTICES) + 1;
        Self {
            stride,
            rows: 0,
            actual: Vec::with_capacity(cap),
            desired: Vec::with_capacity(cap),
            last: None,
        }
    }

    pub(super) fn push(&mut self, (a, d): ([f32; 3], [f32; 3])) {
        if self.rows.is_multiple_of(self.stride) {
            if self.actual.len() >= 2 * TOOL_PATH_VERTICES {
                // Keep rows 0, 2s, 4s, …: the path of stride 2s.
                let keep = |v: &mut Vec<[f32; 3]>| {
                    let mut i = 0;
                    v.retain(|_| {
                        i += 1;
                        (i - 1) % 2 == 0
                    });
                };
                keep(&mut self.actual);
                keep(&mut self.desired);
                self.stride *= 2;
            }
            if self.rows.is_multiple_of(self.stride) {
                self.actual.push(a);
                self.desired.push(d);
            }
        }
        self.rows += 1;
        self.last = Some((a, d));
    }

    pub(super) fn finish(mut self) -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
        if let Some((a, d)) = self.last {
            self.actual.push(a);
            self.desired.push(d);
        }
        (self.actual, self.desired)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(i: usize) -> ([f32; 3], [f32; 3]) {
        let x = i as f32;
        ([x, 0.0, 0.0], [x, 1.0, 0.0])
    }

    /// The rows the whole-trace decimation keeps: every `⌈N/5000⌉`-th and the last.
    fn whole(len: usize) -> Vec<f32> {
        let step = len.div_ceil(TOOL_PATH_VERTICES).max(1);
        (0..len)
            .step_by(step)
            .chain([len - 1])
            .map(|i| i as f32)
            .collect()
    }

    #[test]
    fn the_streamed_tool_path_is_the_whole_traces_when_the_length_is_known() {
        for len in [1, 2, 4999, 5000, 5001, 12_345, 600_000] {
            let mut p = ToolPath::new(len);
            (0..len).for_each(|i| p.push(point(i)));
            let (a, d) = p.finish();
            let xs: Vec<f32> = a.iter().map(|v| v[0]).collect();
            assert_eq!(xs, whole(len), "{len} rows");
            assert!(d.iter().all(|v| v[1] == 1.0));
        }
    }

    #[test]
    fn the_streamed_tool_path_stays_bounded_when_the_length_is_unknown() {
        for (expected, len) in [(0, 600_000), (1000, 100_000), (0, 3)] {
            let mut p = ToolPath::new(expected);
            (0..len).for_each(|i| p.push(point(i)));
            let (a, _) = p.finish();
            assert!(a.len() <= 2 * TOOL_PATH_VERTICES + 1, "{}", a.len());
            // Evenly spaced from row 0, and the last row.
            let xs: Vec<f32> = a.iter().map(|v| v[0]).collect();
            assert_eq!(xs[0], 0.0);
            assert_eq!(*xs.last().unwrap(), (len - 1) as f32);
            if xs.len() > 3 {
                let s = xs[1] - xs[0];
                assert!(xs[..xs.len() - 1].windows(2).all(|w| w[1] - w[0] == s));
            }
        }
    }
}
