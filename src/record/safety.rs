//! Safety figures per obstacle (issue 18, item 4): peak contact force, peak pressure where a
//! contact area is defined, impulse transferred, their ratios to the user's limits
//! (`max_force`, `max_pressure`, the body-region idea of ISO/TS 15066) and the times a limit
//! was exceeded.
//!
//! The pressure of a soft-tissue patch is its force over the contact-area estimate at the
//! static-equivalent depth, [`SoftPatch::load_area`](crate::sim::SoftPatch::load_area)
//! ([`SoftPatch::pressure`](crate::sim::SoftPatch::pressure)); a rigid contact has no area (its
//! penetration is the solver's tolerance, not tissue), so no pressure.

/// The limits the user gives for one obstacle (a body region).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SafetyLimits {
    /// Largest allowed contact force (N).
    pub max_force: Option<f64>,
    /// Largest allowed contact pressure (N/cm²).
    pub max_pressure: Option<f64>,
}

/// The safety figures of one obstacle over a run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ObstacleSafety {
    /// Obstacle name.
    pub name: String,
    /// Its limits.
    pub limits: SafetyLimits,
    /// Peak of the obstacle's total contact force on the robot, `‖Σ F‖` (N).
    pub peak_force: f64,
    /// When the peak force occurred (s).
    pub peak_force_t: f64,
    /// Peak pressure of its soft patches (N/cm²); `None` without a patch with an area.
    pub peak_pressure: Option<f64>,
    /// Impulse transferred, `∫ ‖Σ F‖ dt` (N·s).
    pub impulse: f64,
    /// Times the force rose above `max_force`.
    pub force_exceeded: usize,
    /// Times the pressure rose above `max_pressure`.
    pub pressure_exceeded: usize,
}

impl ObstacleSafety {
    /// `peak_force / max_force`, if the limit is given.
    pub fn force_ratio(&self) -> Option<f64> {
        self.limits.max_force.map(|m| self.peak_force / m)
    }

    /// `peak_pressure / max_pressure`, if both are defined.
    pub fn pressure_ratio(&self) -> Option<f64> {
        self.limits
            .max_pressure
            .zip(self.peak_pressure)
            .map(|(m, p)| p / m)
    }

    /// The summary lines of this obstacle: (label, value).
    pub fn rows(&self) -> Vec<(String, String)> {
        let ratio = |r: Option<f64>| r.map_or(String::new(), |r| format!(" ({:.2}× limit)", r));
        let n = &self.name;
        let pressure = self
            .peak_pressure
            .map_or("— (no contact area)".into(), |p| {
                format!("{p:.2} N/cm²{}", ratio(self.pressure_ratio()))
            });
        vec![
            (
                format!("{n}: peak force"),
                format!(
                    "{:.2} N at {:.3} s{}",
                    self.peak_force,
                    self.peak_force_t,
                    ratio(self.force_ratio())
                ),
            ),
            (format!("{n}: peak pressure"), pressure),
            (format!("{n}: impulse"), format!("{:.3} N·s", self.impulse)),
            (
                format!("{n}: limits exceeded"),
                format!(
                    "force {} time(s), pressure {} time(s)",
                    self.force_exceeded, self.pressure_exceeded
                ),
            ),
        ]
    }
}

/// Which limit a step newly exceeded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Exceeded {
    /// The force rose above `max_force` (N, the force).
    Force(f64),
    /// The pressure rose above `max_pressure` (N/cm², the pressure).
    Pressure(f64),
}

/// Accumulates [`ObstacleSafety`] step by step, in constant memory.
#[derive(Clone, Debug, Default)]
pub struct SafetyMonitor {
    figures: Vec<ObstacleSafety>,
    over_force: Vec<bool>,
    over_pressure: Vec<bool>,
}

impl SafetyMonitor {
    /// A monitor of the obstacles `(name, limits)`, in the scene's order.
    pub fn new(obstacles: impl IntoIterator<Item = (String, SafetyLimits)>) -> Self {
        let figures: Vec<ObstacleSafety> = obstacles
            .into_iter()
            .map(|(name, limits)| ObstacleSafety {
                name,
                limits,
                ..Default::default()
            })
            .collect();
        let n = figures.len();
        Self {
            figures,
            over_force: vec![false; n],
            over_pressure: vec![false; n],
        }
    }

    /// Adds step `t` (length `dt`) of obstacle `i`: its total force magnitude (N) and its
    /// largest patch pressure (N/cm², if any); returns the limits newly exceeded.
    pub fn push(
        &mut self,
        i: usize,
        (t, dt): (f64, f64),
        force: f64,
        pressure: Option<f64>,
    ) -> [Option<Exceeded>; 2] {
        let Some(s) = self.figures.get_mut(i) else {
            return [None, None];
        };
        if force > s.peak_force {
            s.peak_force = force;
            s.peak_force_t = t;
        }
        s.impulse += force * dt;
        if let Some(p) = pressure {
            s.peak_pressure = Some(s.peak_pressure.map_or(p, |q| q.max(p)));
        }
        let over_f = s.limits.max_force.is_some_and(|m| force > m);
        let over_p = s
            .limits
            .max_pressure
            .zip(pressure)
            .is_some_and(|(m, p)| p > m);
        let rose_f = over_f && !self.over_force[i];
        let rose_p = over_p && !self.over_pressure[i];
        s.force_exceeded += usize::from(rose_f);
        s.pressure_exceeded += usize::from(rose_p);
        self.over_force[i] = over_f;
        self.over_pressure[i] = over_p;
        [
            rose_f.then_some(Exceeded::Force(force)),
            rose_p.then(|| Exceeded::Pressure(pressure.unwrap_or(0.0))),
        ]
    }

    /// The figures so far.
    pub fn figures(&self) -> &[ObstacleSafety] {
        &self.figures
    }

    /// Obstacle `i`'s figures.
    pub fn get(&self, i: usize) -> Option<&ObstacleSafety> {
        self.figures.get(i)
    }
}

/// The safety figures of one run as a Markdown table, for the recording (entity `safety`
/// of the run).
pub fn safety_markdown(figures: &[ObstacleSafety]) -> String {
    let mut md = String::from("| figure | value |\n|---|---|\n");
    for (label, value) in figures.iter().flat_map(ObstacleSafety::rows) {
        md.push_str(&format!("| {label} | {value} |\n"));
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Peak, impulse, ratios and one event per rising edge.
    #[test]
    fn figures_and_events() {
        let limits = SafetyLimits {
            max_force: Some(10.0),
            max_pressure: Some(2.0),
        };
        let mut m = SafetyMonitor::new([("torso".to_string(), limits)]);
        let forces = [0.0, 5.0, 12.0, 14.0, 8.0, 11.0, 0.0];
        let mut events = Vec::new();
        for (k, f) in forces.iter().enumerate() {
            let p = (*f > 0.0).then_some(f / 5.0);
            events.extend(
                m.push(0, (k as f64 * 0.1, 0.1), *f, p)
                    .into_iter()
                    .flatten(),
            );
        }
        let s = &m.figures()[0];
        assert_eq!(s.peak_force, 14.0);
        assert!((s.peak_force_t - 0.3).abs() < 1e-12);
        assert!((s.impulse - 5.0).abs() < 1e-12);
        assert_eq!(s.force_ratio(), Some(1.4));
        assert!((s.pressure_ratio().unwrap() - 1.4).abs() < 1e-12);
        assert_eq!(s.force_exceeded, 2);
        assert_eq!(s.pressure_exceeded, 2);
        assert_eq!(events.len(), 4);
        assert_eq!(events[0], Exceeded::Force(12.0));
    }
}
