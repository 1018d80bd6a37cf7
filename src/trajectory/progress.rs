//! The progress of a time-scaled reference: the reference is evaluated at its own time
//! `τ(t)` instead of `t`, with `τ̇ = σ ∈ [0, 1]` (the *scale*, the `ṡ` of speed and
//! separation monitoring) and `τ̈ = σ̇`. A reference `x(τ)` then keeps its path and its
//! derivatives follow by the chain rule:
//!
//! ```text
//! x_d = x(τ),   ẋ_d = x'(τ) σ,   ẍ_d = x''(τ) σ² + x'(τ) σ̇
//! ```
//!
//! (`x'`, `x''`: the reference's own derivatives, what `eval(τ)` returns). With `σ = 1`,
//! `σ̇ = 0` and `τ = t` this is the unscaled reference. Over one control period the jerk
//! `σ̈` is constant ([`ProgressSegment`]), so `τ(t)` is a cubic and `σ` is continuous with
//! a continuous slope: `ẍ_d` is continuous.

use super::orientation::{OrientationSample, OrientationTrajectory};
use super::point::{PointSample, PointTrajectory};

/// The progress at one time: `τ` (s, the reference's own time), `σ = τ̇` (1) and `σ̇` (1/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// `τ` (s).
    pub tau: f64,
    /// `σ = dτ/dt ∈ [0, 1]`.
    pub rate: f64,
    /// `σ̇ = d²τ/dt²` (1/s).
    pub accel: f64,
}

impl Progress {
    /// The unscaled progress at `t`: `τ = t`, `σ = 1`, `σ̇ = 0`.
    ///
    /// ```
    /// use nullspace::trajectory::Progress;
    /// assert_eq!(Progress::unscaled(2.5).tau, 2.5);
    /// ```
    pub fn unscaled(t: f64) -> Self {
        Self {
            tau: t,
            rate: 1.0,
            accel: 0.0,
        }
    }

    /// `x(τ)`, `x'(τ) σ`, `x''(τ) σ² + x'(τ) σ̇` of `p`. Allocation-free.
    ///
    /// ```
    /// use nalgebra::Vector3;
    /// use nullspace::trajectory::{PointTrajectory, Progress, TimeLaw, TimeLawShape};
    /// let law = TimeLaw::new(TimeLawShape::Quintic, 2.0, 0.0).unwrap();
    /// let line = PointTrajectory::Line { from: Vector3::zeros(), to: Vector3::x(), law };
    /// let half = Progress { tau: 1.0, rate: 0.5, accel: 0.0 }.point(&line);
    /// assert_eq!(half.x, line.eval(1.0).x);             // the same point of the path
    /// assert_eq!(half.dx, line.eval(1.0).dx * 0.5);     // at half the speed
    /// ```
    pub fn point(&self, p: &PointTrajectory) -> PointSample {
        let s = p.eval(self.tau);
        PointSample {
            x: s.x,
            dx: s.dx * self.rate,
            ddx: s.ddx * (self.rate * self.rate) + s.dx * self.accel,
        }
    }

    /// `R(τ)`, `ω(τ) σ`, `ω̇(τ) σ² + ω(τ) σ̇` of `o`. Allocation-free.
    pub fn orientation(&self, o: &OrientationTrajectory) -> OrientationSample {
        let s = o.eval(self.tau);
        OrientationSample {
            r: s.r,
            w: s.w * self.rate,
            dw: s.dw * (self.rate * self.rate) + s.w * self.accel,
        }
    }
}

/// One control period of progress: from `start` at `t0`, constant jerk `σ̈ = jerk`:
/// `σ̇(t) = σ̇₀ + j h`, `σ(t) = σ₀ + σ̇₀ h + j h²/2`, `τ(t) = τ₀ + σ₀ h + σ̇₀ h²/2 + j h³/6`
/// with `h = t − t0`. What a generator integrated inside the period (the CLIK) evaluates
/// its task at.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProgressSegment {
    /// Start of the period (s).
    pub t0: f64,
    /// The progress at `t0`.
    pub start: Progress,
    /// `σ̈` over the period (1/s²).
    pub jerk: f64,
}

impl ProgressSegment {
    /// The progress at `t` (exact for the constant jerk, also outside the period).
    ///
    /// ```
    /// use nullspace::trajectory::{Progress, ProgressSegment};
    /// let seg = ProgressSegment { t0: 1.0, start: Progress { tau: 1.0, rate: 1.0, accel: -2.0 }, jerk: 6.0 };
    /// let p = seg.at(1.5);
    /// assert!((p.rate - (1.0 - 1.0 + 0.75)).abs() < 1e-15 && (p.accel - 1.0).abs() < 1e-15);
    /// ```
    pub fn at(&self, t: f64) -> Progress {
        let h = t - self.t0;
        let (s, j) = (self.start, self.jerk);
        Progress {
            tau: s.tau + h * (s.rate + h * (0.5 * s.accel + h * j / 6.0)),
            rate: s.rate + h * (s.accel + 0.5 * h * j),
            accel: s.accel + h * j,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::{TimeLaw, TimeLawShape};
    use nalgebra::{Rotation3, Vector3};

    /// Along a segment of changing scale, the scaled velocity and acceleration are the
    /// central differences of the scaled position and velocity (h = 1e-5 s, to 1e-7), and the
    /// point stays on the nominal line.
    #[test]
    fn scaled_derivatives_are_the_derivatives_of_the_scaled_reference() {
        let law = TimeLaw::new(TimeLawShape::Quintic, 2.0, 0.0)
            .unwrap()
            .with_period(4.0)
            .unwrap();
        let (from, to) = (Vector3::new(0.1, -0.3, 0.6), Vector3::new(0.2, 0.1, 0.5));
        let line = PointTrajectory::Line { from, to, law };
        let slerp = OrientationTrajectory::slerp(
            Rotation3::identity(),
            Rotation3::from_euler_angles(0.3, -0.2, 0.9),
            law,
        );
        let seg = ProgressSegment {
            t0: 0.3,
            start: Progress {
                tau: 0.7,
                rate: 0.8,
                accel: -1.5,
            },
            jerk: 4.0,
        };
        let h = 1e-5;
        for t in [0.31, 0.4, 0.55, 0.62] {
            let (a, m, c) = (seg.at(t - h), seg.at(t), seg.at(t + h));
            let (pa, pm, pc) = (a.point(&line), m.point(&line), c.point(&line));
            assert!(((pc.x - pa.x) / (2.0 * h) - pm.dx).norm() < 1e-7);
            assert!(((pc.dx - pa.dx) / (2.0 * h) - pm.ddx).norm() < 1e-7);
            let d = (pm.x - from).cross(&(to - from)).norm() / (to - from).norm();
            assert!(d < 1e-15, "off the line by {d}");
            let (oa, om, oc) = (
                a.orientation(&slerp),
                m.orientation(&slerp),
                c.orientation(&slerp),
            );
            assert!(((oc.w - oa.w) / (2.0 * h) - om.dw).norm() < 1e-7);
            let rate = (oa.r.inverse() * oc.r).scaled_axis() / (2.0 * h);
            assert!((oa.r * rate - om.w).norm() < 1e-6);
            assert!(((c.tau - a.tau) / (2.0 * h) - m.rate).abs() < 1e-9);
            assert!(((c.rate - a.rate) / (2.0 * h) - m.accel).abs() < 1e-9);
        }
    }
}
