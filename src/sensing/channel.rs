//! One measured signal: bias and white noise, quantization, first-order low-pass, delay.

use nalgebra::DVector;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use super::DelayLine;

/// What one channel does to its signal, per entry (joint). All zero: the measurement is the
/// true value.
#[derive(Clone, Debug, PartialEq)]
pub struct ChannelSpec {
    /// Constant bias `b_i` added to the true value (n; unit of the signal).
    pub bias: DVector<f64>,
    /// Standard deviation `σ_i` of the white Gaussian noise added each step (n, ≥ 0).
    pub sigma: DVector<f64>,
    /// Quantum `Δ` of the reading (`2π / counts` for an encoder of `counts` per revolution);
    /// 0: not quantized.
    pub quantum: f64,
    /// Cut-off frequency `f_c` (Hz) of the first-order low-pass; 0: no filter.
    pub cutoff: f64,
    /// Delay `d` of whole control steps.
    pub delay: usize,
}

impl ChannelSpec {
    /// A channel of `n` entries that measures exactly.
    pub fn exact(n: usize) -> Self {
        Self {
            bias: DVector::zeros(n),
            sigma: DVector::zeros(n),
            quantum: 0.0,
            cutoff: 0.0,
            delay: 0,
        }
    }
}

/// A measured signal of `n` entries, preallocated: each [`Channel::measure`] turns the true
/// value `x_k` into the measurement `y_k` in four stages,
///
/// ```text
/// u_k = x_k + b + σ ∘ w_k,         w_k ~ N(0, 1) per entry (white)
/// v_k = Δ · round(u_k / Δ)          (when Δ > 0)
/// f_k = f_{k−1} + α (v_k − f_{k−1}), α = 1 − exp(−2π f_c dt), f_0 = v_0   (when f_c > 0)
/// y_k = f_{k−d}                     (f_0 while k < d)
/// ```
///
/// The low-pass is the exact discretisation of `τ_f ḟ = v − f`, `τ_f = 1/(2π f_c)`, for `v`
/// held over each step. Entry `i` draws its noise `w_k` from its own ChaCha8 stream,
/// [`noise_stream`]`(seed, name, i)`: a channel's noise does not depend on any other channel's
/// or joint's settings.
#[derive(Clone, Debug)]
pub struct Channel {
    /// Bias `b` (n).
    bias: DVector<f64>,
    /// Noise standard deviation `σ` (n).
    sigma: DVector<f64>,
    /// Quantum `Δ` (0: none).
    quantum: f64,
    /// Low-pass coefficient `α ∈ (0, 1]` (1: no filter).
    alpha: f64,
    /// Filter state `f_{k−1}` (n).
    filtered: DVector<f64>,
    /// Whether a sample was measured (the filter starts at the first one).
    started: bool,
    /// The delay of the filtered signal.
    delay: DelayLine,
    /// One noise generator per entry (n).
    rngs: Vec<ChaCha8Rng>,
}

/// The ChaCha8 stream number of entry `joint` (0-based) of the channel `name`: the 64-bit
/// FNV-1a hash of the name's bytes followed by the joint index (8 bytes, little-endian).
/// Stable across runs, platforms and builds.
///
/// ```
/// use nullspace::sensing::stream_id;
///
/// assert_eq!(stream_id("q", 0), stream_id("q", 0));
/// assert_ne!(stream_id("q", 0), stream_id("q", 1));
/// assert_ne!(stream_id("q", 0), stream_id("qd", 0));
/// ```
pub fn stream_id(name: &str, joint: usize) -> u64 {
    const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    let bytes = name.bytes().chain((joint as u64).to_le_bytes());
    bytes.fold(OFFSET, |h, b| (h ^ u64::from(b)).wrapping_mul(PRIME))
}

/// The noise generator of entry `joint` of channel `name` under the scene's `seed`: ChaCha8
/// keyed by `seed` (`seed_from_u64`), on stream [`stream_id`]`(name, joint)`.
///
/// ```
/// use rand::Rng;
/// use nullspace::sensing::noise_stream;
///
/// let (mut a, mut b) = (noise_stream(7, "q", 2), noise_stream(7, "q", 2));
/// assert_eq!(a.random::<u64>(), b.random::<u64>());
/// assert_ne!(noise_stream(7, "q", 2).random::<u64>(), noise_stream(7, "qd", 2).random::<u64>());
/// ```
pub fn noise_stream(seed: u64, name: &str, joint: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream_id(name, joint));
    rng
}

impl Channel {
    /// The channel `name` (its noise streams, [`noise_stream`]) of `spec` at control step
    /// `dt` (s), noise seeded by `seed`.
    pub fn new(spec: &ChannelSpec, dt: f64, seed: u64, name: &str) -> Self {
        let n = spec.sigma.len();
        let alpha = if spec.cutoff > 0.0 {
            1.0 - (-2.0 * std::f64::consts::PI * spec.cutoff * dt).exp()
        } else {
            1.0
        };
        Self {
            bias: spec.bias.clone(),
            sigma: spec.sigma.clone(),
            quantum: spec.quantum,
            alpha,
            filtered: DVector::zeros(n),
            started: false,
            delay: DelayLine::new(n, spec.delay),
            rngs: (0..n).map(|i| noise_stream(seed, name, i)).collect(),
        }
    }

    /// The low-pass coefficient `α` (1 without a filter).
    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// The filtered value `f_k` of the last measurement, before the delay (n).
    pub fn undelayed(&self) -> &DVector<f64> {
        &self.filtered
    }

    /// Measures the true value `x` (n) into `y` (n), each entry with `σ_i > 0` drawing one
    /// value from its own stream.
    pub fn measure(&mut self, x: &DVector<f64>, y: &mut DVector<f64>) {
        for i in 0..self.sigma.len() {
            // Each stage only when configured: an exact channel copies `x` bit for bit
            // (`x + 0.0` would turn −0 into +0; `f + 1·(u − f)` is not always `u`).
            let mut u = x[i];
            if self.bias[i] != 0.0 {
                u += self.bias[i];
            }
            if self.sigma[i] > 0.0 {
                let w: f64 = self.rngs[i].sample(StandardNormal);
                u += self.sigma[i] * w;
            }
            if self.quantum > 0.0 {
                u = self.quantum * (u / self.quantum).round();
            }
            let f = &mut self.filtered[i];
            *f = if self.started && self.alpha < 1.0 {
                *f + self.alpha * (u - *f)
            } else {
                u
            };
        }
        self.started = true;
        self.delay.push(&self.filtered, y);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn channel(spec: &ChannelSpec, dt: f64) -> Channel {
        Channel::new(spec, dt, 7, "x")
    }

    #[test]
    fn an_exact_channel_passes_the_value_through_bit_for_bit() {
        let mut c = channel(&ChannelSpec::exact(3), 1e-3);
        let mut y = DVector::zeros(3);
        for x in [vec![0.1, -2.5e-7, 3.0], vec![-0.0, 1e300, -7.25]] {
            let x = DVector::from_vec(x);
            c.measure(&x, &mut y);
            let bits = |v: &DVector<f64>| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&y), bits(&x));
        }
    }

    #[test]
    fn bias_adds_and_quantization_rounds_to_the_quantum() {
        let mut spec = ChannelSpec::exact(2);
        spec.bias = DVector::from_vec(vec![0.5, -0.25]);
        spec.quantum = 0.1;
        let mut c = channel(&spec, 1e-3);
        let mut y = DVector::zeros(2);
        c.measure(&DVector::from_vec(vec![1.04, 1.0]), &mut y);
        assert!(
            (y[0] - 1.5).abs() < 1e-12 && (y[1] - 0.8).abs() < 1e-12,
            "{y}"
        );
    }

    /// A step input through the low-pass follows `1 − (1 − α)^k`, and `α` is the exact
    /// discretisation of the time constant `1/(2π f_c)`.
    #[test]
    fn the_low_pass_answers_a_step_with_its_time_constant() {
        let mut spec = ChannelSpec::exact(1);
        spec.cutoff = 10.0;
        let dt = 1e-3;
        let mut c = channel(&spec, dt);
        let tau_f = 1.0 / (2.0 * std::f64::consts::PI * 10.0);
        assert!((c.alpha() - (1.0 - (-dt / tau_f).exp())).abs() < 1e-15);
        let mut y = DVector::zeros(1);
        c.measure(&DVector::zeros(1), &mut y);
        let k = (tau_f / dt).round() as i32;
        for _ in 0..k {
            c.measure(&DVector::from_element(1, 1.0), &mut y);
        }
        let expect = 1.0 - (1.0 - c.alpha()).powi(k);
        assert!((y[0] - expect).abs() < 1e-12);
        assert!(
            (y[0] - (1.0 - (-1.0f64).exp())).abs() < 0.02,
            "≈ 63 % after τ_f"
        );
    }
}
