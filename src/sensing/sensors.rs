//! The sensors of one run: the three measured channels, the torque delay and the noise
//! generator.

use nalgebra::DVector;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::{Channel, ChannelSpec, DelayLine};

/// What the controller measures, and when its torque arrives: built by
/// [`SensorConfig::build`](super::SensorConfig::build), preallocated (a step allocates
/// nothing).
///
/// Each step the run loop calls [`Sensors::measure_state`] with the true `q_k, q̇_k`, then
/// (with a joint-torque sensor) [`Sensors::measure_tau`] on the true `τ_ext` of step `k−1`,
/// and [`Sensors::delay_torque`] on the controller's `τ_k`. The noise of `q`, `q̇`, `τ_msr`
/// is drawn in that order from one ChaCha8 stream seeded by `seed`.
///
/// # Examples
///
/// ```
/// use nalgebra::DVector;
/// use nullspace::sensing::SensorConfig;
///
/// let config: SensorConfig = toml::from_str("seed = 3\nq_sigma = 1e-3\ndelay = 1")?;
/// let mut sensors = config.build(2, 1e-3)?;
/// let (q, qd) = (DVector::from_vec(vec![0.5, -0.5]), DVector::zeros(2));
/// sensors.measure_state(&q, &qd);
/// assert!((sensors.q() - &q).amax() < 1e-2); // noisy, close
/// assert_eq!(sensors.qd(), &qd); // no q̇ settings: exact
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug)]
pub struct Sensors {
    /// The noise generator (ChaCha8, seeded).
    rng: ChaCha8Rng,
    /// `q` channel.
    q_channel: Channel,
    /// `q̇` channel.
    qd_channel: Channel,
    /// `τ_msr` channel (the joint-torque sensor).
    tau_channel: Channel,
    /// Measured `q_k` (n, rad).
    q: DVector<f64>,
    /// Measured `q̇_k` (n, rad/s).
    qd: DVector<f64>,
    /// Measured `τ_msr` (n, N·m).
    tau_msr: DVector<f64>,
    /// The delay of the applied torque.
    torque_delay: DelayLine,
    /// The torque that reaches the joints this step (n, N·m).
    torque: DVector<f64>,
}

impl Sensors {
    /// Sensors with noise seed `seed`, channels `[q, q̇, τ_msr]` (n entries each), a delay of
    /// `tau_delay` steps on the applied torque, at control step `dt` (s).
    pub fn new(seed: u64, channels: [&ChannelSpec; 3], tau_delay: usize, dt: f64) -> Self {
        let n = channels[0].sigma.len();
        Self {
            rng: ChaCha8Rng::seed_from_u64(seed),
            q_channel: Channel::new(channels[0], dt),
            qd_channel: Channel::new(channels[1], dt),
            tau_channel: Channel::new(channels[2], dt),
            q: DVector::zeros(n),
            qd: DVector::zeros(n),
            tau_msr: DVector::zeros(n),
            torque_delay: DelayLine::new(n, tau_delay),
            torque: DVector::zeros(n),
        }
    }

    /// Measures the true state `q_k, q̇_k` (n each): [`Sensors::q`], [`Sensors::qd`].
    pub fn measure_state(&mut self, q: &DVector<f64>, qd: &DVector<f64>) {
        self.q_channel.measure(q, &mut self.rng, &mut self.q);
        self.qd_channel.measure(qd, &mut self.rng, &mut self.qd);
    }

    /// Measures the true interaction torque (n) with the joint-torque sensor:
    /// [`Sensors::tau_msr`].
    pub fn measure_tau(&mut self, tau_ext: &DVector<f64>) {
        self.tau_channel
            .measure(tau_ext, &mut self.rng, &mut self.tau_msr);
    }

    /// Passes the controller's `τ_k` (n) through the torque delay: [`Sensors::torque`] is
    /// `τ_{k − tau_delay}`.
    pub fn delay_torque(&mut self, tau: &DVector<f64>) {
        self.torque_delay.push(tau, &mut self.torque);
    }

    /// Measured `q_k` (n, rad).
    pub fn q(&self) -> &DVector<f64> {
        &self.q
    }

    /// Measured `q̇_k` (n, rad/s).
    pub fn qd(&self) -> &DVector<f64> {
        &self.qd
    }

    /// Measured `τ_msr` (n, N·m).
    pub fn tau_msr(&self) -> &DVector<f64> {
        &self.tau_msr
    }

    /// The torque that reaches the joints this step, before the engine's clamp (n, N·m).
    pub fn torque(&self) -> &DVector<f64> {
        &self.torque
    }

    /// The delay of the applied torque (steps).
    pub fn torque_delay(&self) -> usize {
        self.torque_delay.delay()
    }
}
