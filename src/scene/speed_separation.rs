//! `[speed_separation]`: speed and separation monitoring (ISO/TS 15066) of the scene's
//! obstacles (people), its parameters and their checks. The run's stage is `ssm_stage.rs`.
//!
//! ```toml
//! [speed_separation]
//! obstacles = ["person"]       # default: every obstacle
//! human_speed = 1.6            # m/s, v_h (ISO 13855's walking speed; default 1.6)
//! reaction_time = 0.1          # s, T_r
//! stopping_time = 0.3          # s, T_s: fixed (the scale's law stops in T_s from full speed)
//! intrusion = 0.0              # m, C (default 0)
//! uncertainty = 0.02           # m, Z_d + Z_r (default 0)
//! ```
//!
//! The protective separation distance of each listed obstacle, every step:
//! `S_p = v_h (T_r + T_s) + v_r (T_r + T_s) + C + Z_d + Z_r` (`S_h + S_r + S_s + C + Z`,
//! with the stopping distance `S_s` bounded by `v_r T_s`: the robot's speed towards the
//! person does not grow while it stops), `v_r` the robot's speed towards the obstacle.

use serde::Deserialize;

use super::SceneError;

/// `[speed_separation]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpeedSeparationSection {
    /// The obstacles monitored, by name; default: every obstacle of the scene.
    #[serde(default)]
    pub obstacles: Option<Vec<String>>,
    /// `v_h`, the person's speed towards the robot (m/s, ≥ 0); default 1.6 (ISO 13855).
    #[serde(default = "default_human_speed")]
    pub human_speed: f64,
    /// `T_r`, the robot's reaction time (s, ≥ 0).
    pub reaction_time: f64,
    /// `T_s`, the robot's stopping time (s, > 0): fixed, the time the scale's law takes
    /// from full speed to rest.
    pub stopping_time: f64,
    /// `C`, the intrusion distance (m, ≥ 0); default 0.
    #[serde(default)]
    pub intrusion: f64,
    /// `Z_d + Z_r`, the position uncertainties of the person and the robot (m, ≥ 0);
    /// default 0.
    #[serde(default)]
    pub uncertainty: f64,
}

fn default_human_speed() -> f64 {
    1.6
}

impl SpeedSeparationSection {
    /// `T_r + T_s` (s).
    pub fn horizon(&self) -> f64 {
        self.reaction_time + self.stopping_time
    }

    /// The part of `S_p` that does not depend on the robot's speed:
    /// `v_h (T_r + T_s) + C + Z_d + Z_r` (m).
    pub fn static_part(&self) -> f64 {
        self.human_speed * self.horizon() + self.intrusion + self.uncertainty
    }

    /// `S_p` at the robot's speed `v_r` (m/s) towards the obstacle (m).
    ///
    /// ```
    /// use nullspace::scene::SpeedSeparationSection;
    /// let s: SpeedSeparationSection = toml::from_str(
    ///     "reaction_time = 0.1\nstopping_time = 0.3\nuncertainty = 0.02").unwrap();
    /// assert!((s.protective(0.5) - (1.6 * 0.4 + 0.5 * 0.4 + 0.02)).abs() < 1e-12);
    /// ```
    pub fn protective(&self, robot_speed: f64) -> f64 {
        self.static_part() + robot_speed * self.horizon()
    }
}

/// Checks `[speed_separation]` (when the scene has it) of a scene with the obstacles
/// `known` (names): every time, speed and distance finite and not negative
/// (`stopping_time` > 0), and every listed obstacle in the scene.
pub(super) fn check(
    section: Option<&SpeedSeparationSection>,
    known: &[String],
    file: &str,
) -> Result<(), SceneError> {
    let Some(s) = section else {
        return Ok(());
    };
    let field = |f: &str| format!("speed_separation.{f}");
    for (name, v) in [
        ("human_speed", s.human_speed),
        ("reaction_time", s.reaction_time),
        ("intrusion", s.intrusion),
        ("uncertainty", s.uncertainty),
    ] {
        if v.is_nan() || v < 0.0 || v.is_infinite() {
            return Err(SceneError::field(
                file,
                field(name),
                format!("must be ≥ 0, got {v}"),
            ));
        }
    }
    if !(s.stopping_time > 0.0 && s.stopping_time.is_finite()) {
        return Err(SceneError::field(
            file,
            field("stopping_time"),
            format!("must be > 0, got {}", s.stopping_time),
        ));
    }
    if known.is_empty() {
        return Err(SceneError::field(
            file,
            field("obstacles"),
            "the scene has no obstacles to monitor",
        ));
    }
    if let Some(names) = &s.obstacles {
        if names.is_empty() {
            return Err(SceneError::field(
                file,
                field("obstacles"),
                "lists no obstacle (leave it out to monitor every obstacle)",
            ));
        }
        for (i, n) in names.iter().enumerate() {
            if !known.contains(n) {
                return Err(SceneError::field(
                    file,
                    format!("speed_separation.obstacles[{i}]"),
                    format!(
                        "no obstacle named '{n}' (the scene has: {})",
                        known.join(", ")
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// The monitored obstacles' names: the listed ones, or every one of `known` (the scene's).
pub(super) fn monitored(s: &SpeedSeparationSection, known: &[String]) -> Vec<String> {
    match &s.obstacles {
        Some(names) => names.clone(),
        None => known.to_vec(),
    }
}

/// The trace columns of `[speed_separation]`: the limiting obstacle's separation and
/// protective distance (m), and the scale `ṡ`.
pub const SSM_COLUMNS: [&str; 3] = ["ssm_separation", "ssm_protective", "ssm_scale"];
