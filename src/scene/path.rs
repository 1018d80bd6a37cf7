//! Keyframe paths: how an obstacle's driver moves (approach, press, withdraw).

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::Deserialize;

use super::SceneError;

/// One keyframe: the driver is at `position` (m) turned by `rpy` (rad, roll-pitch-yaw about
/// fixed x, y, z as in URDF) at time `t` (s).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Keyframe {
    /// Time (s).
    pub t: f64,
    /// Position in the world frame (m).
    pub position: [f64; 3],
    /// Orientation as roll, pitch, yaw (rad); zero if omitted.
    #[serde(default)]
    pub rpy: [f64; 3],
}

/// A path through keyframes with a cosine blend between consecutive keys (zero velocity at
/// every key), held at the first key before it and at the last key after it.
///
/// With a period `P` ([`KeyframePath::with_period`]) the keys repeat: from the first key's
/// time `t₀` on, the driver at `t` is where the keys put it at `t₀ + ((t − t₀) mod P)`; between
/// the last key and `t₀ + P` it holds at the last key, which must equal the first (so the
/// driver never jumps).
#[derive(Clone, Debug, PartialEq)]
pub struct KeyframePath {
    keys: Vec<(f64, Vector3<f64>, UnitQuaternion<f64>)>,
    period: Option<f64>,
}

impl KeyframePath {
    /// Checks the keyframes (at least one, finite, strictly increasing times); `field` names
    /// them in errors.
    pub fn new(keys: &[Keyframe], file: &str, field: &str) -> Result<Self, SceneError> {
        if keys.is_empty() {
            return Err(SceneError::field(
                file,
                field,
                "needs at least one keyframe",
            ));
        }
        let mut out = Vec::with_capacity(keys.len());
        for (i, k) in keys.iter().enumerate() {
            let all = [k.t].into_iter().chain(k.position).chain(k.rpy);
            if all.into_iter().any(|x| !x.is_finite()) {
                return Err(SceneError::field(
                    file,
                    format!("{field}[{i}]"),
                    "has a non-finite number",
                ));
            }
            if i > 0 && k.t <= keys[i - 1].t {
                return Err(SceneError::field(
                    file,
                    format!("{field}[{i}].t"),
                    format!("times must increase ({} after {})", k.t, keys[i - 1].t),
                ));
            }
            out.push((
                k.t,
                Vector3::from(k.position),
                UnitQuaternion::from_euler_angles(k.rpy[0], k.rpy[1], k.rpy[2]),
            ));
        }
        Ok(Self {
            keys: out,
            period: None,
        })
    }

    /// Repeats the keys every `period` seconds; `keys` are the keyframes `new` was given and
    /// `field` names the period in errors. The period must be finite, cover the keys
    /// (`period ≥ t_last − t₀`, > 0), and the last keyframe must equal the first.
    pub fn with_period(
        mut self,
        period: f64,
        keys: &[Keyframe],
        file: &str,
        field: &str,
    ) -> Result<Self, SceneError> {
        let span = self.end_time() - self.keys[0].0;
        if !period.is_finite() || period <= 0.0 || period < span {
            return Err(SceneError::field(
                file,
                field,
                format!("must be > 0 and at least the keyframes' span of {span} s, got {period}"),
            ));
        }
        if let (Some(first), Some(last)) = (keys.first(), keys.last()) {
            if first.position != last.position || first.rpy != last.rpy {
                return Err(SceneError::field(
                    file,
                    field,
                    "a repeating path needs its last keyframe equal to its first (position and rpy), else the driver jumps at every repeat",
                ));
            }
        }
        self.period = Some(period);
        Ok(self)
    }

    /// The repetition period (s), if any.
    pub fn period(&self) -> Option<f64> {
        self.period
    }

    /// Placement and linear velocity (m/s) at time `t`.
    pub fn at(&self, t: f64) -> (Isometry3<f64>, Vector3<f64>) {
        let pose = |p: Vector3<f64>, r: UnitQuaternion<f64>| {
            Isometry3::from_parts(Translation3::from(p), r)
        };
        let first = self.keys[0];
        if t <= first.0 {
            return (pose(first.1, first.2), Vector3::zeros());
        }
        let t = match self.period {
            Some(p) => first.0 + (t - first.0).rem_euclid(p),
            None => t,
        };
        for w in self.keys.windows(2) {
            let (a, b) = (w[0], w[1]);
            if t < b.0 {
                let span = b.0 - a.0;
                let u = (t - a.0) / span;
                let pi = std::f64::consts::PI;
                let s = 0.5 * (1.0 - (pi * u).cos());
                let ds = 0.5 * pi * (pi * u).sin() / span;
                let p = a.1 + (b.1 - a.1) * s;
                let r = a.2.slerp(&b.2, s);
                return (pose(p, r), (b.1 - a.1) * ds);
            }
        }
        let last = self.keys[self.keys.len() - 1];
        (pose(last.1, last.2), Vector3::zeros())
    }

    /// Time of the last keyframe (s), of the first repetition for a periodic path.
    pub fn end_time(&self) -> f64 {
        self.keys[self.keys.len() - 1].0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(t: f64, x: f64) -> Keyframe {
        Keyframe {
            t,
            position: [x, 0.0, 0.0],
            rpy: [0.0; 3],
        }
    }

    #[test]
    fn blends_smoothly_and_holds_at_the_ends() {
        let p =
            KeyframePath::new(&[key(1.0, 0.0), key(3.0, 1.0), key(4.0, 1.0)], "f", "path").unwrap();
        assert_eq!(p.at(0.0).0.translation.x, 0.0);
        assert!((p.at(2.0).0.translation.x - 0.5).abs() < 1e-12);
        assert_eq!(p.at(10.0).0.translation.x, 1.0);
        // velocity is the derivative of position
        let h = 1e-6;
        let v = (p.at(1.7 + h).0.translation.x - p.at(1.7 - h).0.translation.x) / (2.0 * h);
        assert!((v - p.at(1.7).1.x).abs() < 1e-6);
        assert!(p.at(1.0).1.norm() < 1e-12 && p.at(3.0).1.norm() < 1e-12);
    }

    #[test]
    fn a_periodic_path_repeats_and_holds_between_repeats() {
        let keys = [key(1.0, 0.0), key(2.0, 1.0), key(3.0, 0.0)];
        let p = KeyframePath::new(&keys, "f", "path")
            .unwrap()
            .with_period(5.0, &keys, "f", "obstacles[0].period")
            .unwrap();
        assert_eq!(p.period(), Some(5.0));
        assert_eq!(p.at(0.0).0.translation.x, 0.0);
        for k in 0..4 {
            let t0 = 1.0 + 5.0 * k as f64;
            assert!(
                (p.at(t0 + 1.0).0.translation.x - 1.0).abs() < 1e-9,
                "repeat {k}"
            );
            assert!(
                (p.at(t0 + 0.5).0.translation.x - 0.5).abs() < 1e-9,
                "repeat {k}"
            );
            assert!((p.at(t0 + 0.5).1.x - p.at(1.5).1.x).abs() < 1e-9);
            // held at the last (= first) key between repeats
            assert!(p.at(t0 + 3.5).0.translation.x.abs() < 1e-12);
            assert!(p.at(t0 + 3.5).1.norm() < 1e-12);
        }
        // continuous across the wrap
        let (a, b) = (p.at(6.0 - 1e-9).0, p.at(6.0 + 1e-9).0);
        assert!((a.translation.vector - b.translation.vector).norm() < 1e-6);
    }

    #[test]
    fn a_period_must_cover_the_keys_and_close_the_loop() {
        let keys = [key(1.0, 0.0), key(2.0, 1.0), key(3.0, 0.0)];
        let p = KeyframePath::new(&keys, "f", "path").unwrap();
        for bad in [0.0, -1.0, 1.5, f64::NAN, f64::INFINITY] {
            let e = p
                .clone()
                .with_period(bad, &keys, "f", "obstacles[0].period")
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("obstacles[0].period") && e.contains("span"),
                "{e}"
            );
        }
        let open = [key(1.0, 0.0), key(2.0, 1.0)];
        let e = KeyframePath::new(&open, "f", "path")
            .unwrap()
            .with_period(5.0, &open, "f", "obstacles[0].period")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("obstacles[0].period") && e.contains("equal to its first"),
            "{e}"
        );
    }

    #[test]
    fn rejects_bad_keyframes() {
        assert!(KeyframePath::new(&[], "f", "path").is_err());
        let e = KeyframePath::new(&[key(1.0, 0.0), key(1.0, 1.0)], "f", "obstacles[0].path")
            .unwrap_err()
            .to_string();
        assert!(e.contains("obstacles[0].path[1].t"), "{e}");
    }
}
