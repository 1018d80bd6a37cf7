//! The sensors of one run: the three measured channels (each with its own noise streams),
//! the encoder's velocity and the torque delay.

use nalgebra::DVector;

use super::{Channel, ChannelSpec, DelayLine, QdSource};

/// What the controller measures, and when its torque arrives: built by
/// [`SensorConfig::build`](super::SensorConfig::build), preallocated (a step allocates
/// nothing).
///
/// Each step the run loop calls [`Sensors::measure_state`] with the true `q_k, q̇_k`, then
/// (with a joint-torque sensor) [`Sensors::measure_tau`] on the true `τ_ext` of step `k−1`,
/// and [`Sensors::delay_torque`] on the controller's `τ_k`. Each joint of each channel draws
/// its noise from its own ChaCha8 stream ([`noise_stream`](super::noise_stream)`(seed,
/// "q" | "qd" | "tau", i)`), so one channel's settings leave every other channel's noise as
/// it was.
///
/// With [`QdSource::Encoder`] the `q̇` channel is not fed the true `q̇`: its input is the
/// backward difference of the `q` channel's reading before its delay (quantized, noisy,
/// biased), `v_k = (q̃_k − q̃_{k−1}) / dt` (`v_0 = 0`: no earlier reading), which the `q̇`
/// channel then low-passes (`qd_cutoff`) and delays (`delay`) as usual.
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
    /// `q` channel.
    q_channel: Channel,
    /// `q̇` channel.
    qd_channel: Channel,
    /// `τ_msr` channel (the joint-torque sensor).
    tau_channel: Channel,
    /// With `qd_source = "encoder"`: the last undelayed `q` reading and the backward
    /// difference (n each); `None`: `q̇` is measured on its own.
    encoder: Option<Encoder>,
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
    /// Sensors with noise seed `seed`, channels `[q, q̇, τ_msr]` (n entries each), `q̇` from
    /// `qd_source`, a delay of `tau_delay` steps on the applied torque, at control step `dt`
    /// (s).
    pub fn new(
        seed: u64,
        channels: [&ChannelSpec; 3],
        qd_source: QdSource,
        tau_delay: usize,
        dt: f64,
    ) -> Self {
        let n = channels[0].sigma.len();
        let encoder = match qd_source {
            QdSource::Independent => None,
            QdSource::Encoder => Some(Encoder {
                last: DVector::zeros(n),
                rate: DVector::zeros(n),
                started: false,
                dt,
            }),
        };
        Self {
            q_channel: Channel::new(channels[0], dt, seed, "q"),
            qd_channel: Channel::new(channels[1], dt, seed, "qd"),
            tau_channel: Channel::new(channels[2], dt, seed, "tau"),
            encoder,
            q: DVector::zeros(n),
            qd: DVector::zeros(n),
            tau_msr: DVector::zeros(n),
            torque_delay: DelayLine::new(n, tau_delay),
            torque: DVector::zeros(n),
        }
    }

    /// Measures the true state `q_k, q̇_k` (n each): [`Sensors::q`], [`Sensors::qd`].
    pub fn measure_state(&mut self, q: &DVector<f64>, qd: &DVector<f64>) {
        self.q_channel.measure(q, &mut self.q);
        match self.encoder.as_mut() {
            Some(encoder) => {
                encoder.difference(self.q_channel.undelayed());
                self.qd_channel.measure(&encoder.rate, &mut self.qd);
            }
            None => self.qd_channel.measure(qd, &mut self.qd),
        }
    }

    /// Measures the true interaction torque (n) with the joint-torque sensor:
    /// [`Sensors::tau_msr`].
    pub fn measure_tau(&mut self, tau_ext: &DVector<f64>) {
        self.tau_channel.measure(tau_ext, &mut self.tau_msr);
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

/// The velocity of an encoder: the backward difference of its position readings.
#[derive(Clone, Debug)]
struct Encoder {
    /// The last reading `q̃_{k−1}` (n).
    last: DVector<f64>,
    /// `v_k = (q̃_k − q̃_{k−1}) / dt` (n).
    rate: DVector<f64>,
    /// Whether a reading was taken (`v_0 = 0`).
    started: bool,
    /// The control step (s).
    dt: f64,
}

impl Encoder {
    /// `v_k` from the reading `q̃_k` (n).
    fn difference(&mut self, reading: &DVector<f64>) {
        for i in 0..self.rate.len() {
            self.rate[i] = match self.started {
                true => (reading[i] - self.last[i]) / self.dt,
                false => 0.0,
            };
        }
        self.last.copy_from(reading);
        self.started = true;
    }
}
