//! A delay of whole control steps on a vector signal.

use nalgebra::DVector;

/// Delays a vector signal of `n` entries by `d` whole steps: the output of push `k` is the
/// input of push `k − d`, and the first input while `k < d` (the signal is held at its first
/// value until the delay has filled).
///
/// # Examples
///
/// ```
/// use nalgebra::DVector;
/// use nullspace::sensing::DelayLine;
///
/// let mut line = DelayLine::new(1, 2);
/// let mut out = DVector::zeros(1);
/// for (x, expect) in [(1.0, 1.0), (2.0, 1.0), (3.0, 1.0), (4.0, 2.0), (5.0, 3.0)] {
///     line.push(&DVector::from_element(1, x), &mut out);
///     assert_eq!(out[0], expect);
/// }
/// ```
#[derive(Clone, Debug)]
pub struct DelayLine {
    /// Entries per sample `n`.
    n: usize,
    /// Delay `d` (steps).
    delay: usize,
    /// Ring of the last `d + 1` samples, `(d + 1)·n` values, sample `k` at slot `k mod (d+1)`.
    ring: Vec<f64>,
    /// Samples pushed so far.
    pushed: usize,
}

impl DelayLine {
    /// A delay of `delay` steps on samples of `n` entries (allocates its ring once).
    pub fn new(n: usize, delay: usize) -> Self {
        Self {
            n,
            delay,
            ring: vec![0.0; n * (delay + 1)],
            pushed: 0,
        }
    }

    /// The delay `d` (steps).
    pub fn delay(&self) -> usize {
        self.delay
    }

    /// Pushes sample `k` (`x`, n entries) and writes sample `k − d` into `out` (n entries).
    pub fn push(&mut self, x: &DVector<f64>, out: &mut DVector<f64>) {
        let (n, slots) = (self.n, self.delay + 1);
        if self.pushed == 0 {
            for slot in self.ring.chunks_exact_mut(n.max(1)) {
                slot.copy_from_slice(&x.as_slice()[..n]);
            }
        }
        let write = self.pushed % slots;
        self.ring[write * n..(write + 1) * n].copy_from_slice(&x.as_slice()[..n]);
        let read = (self.pushed + 1) % slots;
        out.as_mut_slice()[..n].copy_from_slice(&self.ring[read * n..(read + 1) * n]);
        self.pushed += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_delay_passes_through() {
        let mut line = DelayLine::new(2, 0);
        let mut out = DVector::zeros(2);
        for k in 0..5 {
            let x = DVector::from_vec(vec![k as f64, -(k as f64)]);
            line.push(&x, &mut out);
            assert_eq!(out, x);
        }
    }

    #[test]
    fn the_output_is_the_input_of_d_steps_before() {
        for d in 1..5 {
            let mut line = DelayLine::new(3, d);
            let mut out = DVector::zeros(3);
            let sample = |k: usize| DVector::from_fn(3, |i, _| (10 * k + i) as f64);
            for k in 0..20 {
                line.push(&sample(k), &mut out);
                assert_eq!(out, sample(k.saturating_sub(d)), "d = {d}, k = {k}");
            }
        }
    }
}
