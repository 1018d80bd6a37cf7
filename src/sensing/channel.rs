//! One measured signal: bias and white noise, quantization, first-order low-pass, delay.

use nalgebra::DVector;
use rand::Rng;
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
/// held over each step.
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
}

impl Channel {
    /// The channel of `spec` at control step `dt` (s).
    pub fn new(spec: &ChannelSpec, dt: f64) -> Self {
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
        }
    }

    /// The low-pass coefficient `α` (1 without a filter).
    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// Measures the true value `x` (n) into `y` (n), drawing the noise from `rng` (one draw
    /// per entry with `σ_i > 0`, in entry order).
    pub fn measure(&mut self, x: &DVector<f64>, rng: &mut impl Rng, y: &mut DVector<f64>) {
        for i in 0..self.sigma.len() {
            // Each stage only when configured: an exact channel copies `x` bit for bit
            // (`x + 0.0` would turn −0 into +0; `f + 1·(u − f)` is not always `u`).
            let mut u = x[i];
            if self.bias[i] != 0.0 {
                u += self.bias[i];
            }
            if self.sigma[i] > 0.0 {
                let w: f64 = rng.sample(StandardNormal);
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
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn rng() -> ChaCha8Rng {
        ChaCha8Rng::seed_from_u64(7)
    }

    #[test]
    fn an_exact_channel_passes_the_value_through_bit_for_bit() {
        let mut c = Channel::new(&ChannelSpec::exact(3), 1e-3);
        let mut y = DVector::zeros(3);
        for x in [vec![0.1, -2.5e-7, 3.0], vec![-0.0, 1e300, -7.25]] {
            let x = DVector::from_vec(x);
            c.measure(&x, &mut rng(), &mut y);
            let bits = |v: &DVector<f64>| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&y), bits(&x));
        }
    }

    #[test]
    fn bias_adds_and_quantization_rounds_to_the_quantum() {
        let mut spec = ChannelSpec::exact(2);
        spec.bias = DVector::from_vec(vec![0.5, -0.25]);
        spec.quantum = 0.1;
        let mut c = Channel::new(&spec, 1e-3);
        let mut y = DVector::zeros(2);
        c.measure(&DVector::from_vec(vec![1.04, 1.0]), &mut rng(), &mut y);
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
        let mut c = Channel::new(&spec, dt);
        let tau_f = 1.0 / (2.0 * std::f64::consts::PI * 10.0);
        assert!((c.alpha() - (1.0 - (-dt / tau_f).exp())).abs() < 1e-15);
        let mut y = DVector::zeros(1);
        c.measure(&DVector::zeros(1), &mut rng(), &mut y);
        let k = (tau_f / dt).round() as i32;
        for _ in 0..k {
            c.measure(&DVector::from_element(1, 1.0), &mut rng(), &mut y);
        }
        let expect = 1.0 - (1.0 - c.alpha()).powi(k);
        assert!((y[0] - expect).abs() < 1e-12);
        assert!(
            (y[0] - (1.0 - (-1.0f64).exp())).abs() < 0.02,
            "≈ 63 % after τ_f"
        );
    }
}
