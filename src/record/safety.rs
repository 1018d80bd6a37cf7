//! Safety figures per obstacle (issue 18, item 4): peak contact force, peak pressure where a
//! contact area is defined, impulse transferred, their ratios to the user's limits
//! (`max_force`, `max_pressure`, the body-region idea of ISO/TS 15066) and the times a limit
//! was exceeded.
//!
//! The pressure of a soft-tissue patch is its force over the contact-area estimate at the
//! static-equivalent depth, [`SoftPatch::load_area`](crate::sim::SoftPatch::load_area)
//! ([`SoftPatch::pressure`](crate::sim::SoftPatch::pressure)); a rigid contact has no area (its
//! penetration is the solver's tolerance, not tissue), so no pressure.
//!
//! Beside each obstacle's figures, one entry per body region of its parts
//! ([`BodyRegion`]): the force and pressure of the contacts on the parts of that region
//! only, against the region's ISO/TS 15066 quasi-static limits.

use crate::sim::BodyRegion;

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
    /// Obstacle name; for a region's entry `<obstacle>/<region>`.
    pub name: String,
    /// The body region of a region's entry (its limits are the region's); `None` for an
    /// obstacle's own entry.
    pub region: Option<BodyRegion>,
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

    /// The summary line of a region's entry: (label, value), e.g. `("arm/hand: ISO/TS
    /// 15066", "peak 37.0 N of 140 N allowed (0.26×), 12.00 N/cm² of 190 N/cm²")`.
    fn region_row(&self, region: BodyRegion) -> (String, String) {
        let pressure = self.peak_pressure.map_or(String::new(), |p| {
            format!(", {p:.2} N/cm² of {} N/cm²", region.max_pressure())
        });
        let over = self.force_exceeded + self.pressure_exceeded;
        let exceeded = match over {
            0 => String::new(),
            n => format!(", exceeded {n} time(s)"),
        };
        let value = match self.peak_force > 0.0 {
            true => format!(
                "peak {:.1} N of {} N allowed ({:.2}×){pressure}{exceeded}",
                self.peak_force,
                region.max_force(),
                self.peak_force / region.max_force()
            ),
            false => format!("no contact ({} N allowed)", region.max_force()),
        };
        (format!("{}: ISO/TS 15066", self.name), value)
    }

    /// The summary lines of this obstacle (or region): (label, value).
    pub fn rows(&self) -> Vec<(String, String)> {
        if let Some(region) = self.region {
            return vec![self.region_row(region)];
        }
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
    /// Per region entry (after the obstacles' in `figures`): its obstacle's index.
    region_of: Vec<usize>,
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
            region_of: Vec::new(),
            over_force: vec![false; n],
            over_pressure: vec![false; n],
        }
    }

    /// Adds an entry per `(obstacle index, obstacle name, region)`, after the obstacles',
    /// with the region's ISO/TS 15066 limits ([`BodyRegion::max_force`],
    /// [`BodyRegion::max_pressure`]).
    pub fn with_regions(
        mut self,
        regions: impl IntoIterator<Item = (usize, String, BodyRegion)>,
    ) -> Self {
        for (i, name, region) in regions {
            self.figures.push(ObstacleSafety {
                name: format!("{name}/{}", region.name()),
                region: Some(region),
                limits: SafetyLimits {
                    max_force: Some(region.max_force()),
                    max_pressure: Some(region.max_pressure()),
                },
                ..Default::default()
            });
            self.region_of.push(i);
            self.over_force.push(false);
            self.over_pressure.push(false);
        }
        self
    }

    /// The number of region entries ([`SafetyMonitor::with_regions`]).
    pub fn region_count(&self) -> usize {
        self.region_of.len()
    }

    /// Region entry `j`: (its index into [`SafetyMonitor::figures`], its obstacle's index,
    /// the region).
    pub fn region(&self, j: usize) -> Option<(usize, usize, BodyRegion)> {
        let k = self.figures.len() - self.region_of.len() + j;
        let i = *self.region_of.get(j)?;
        Some((k, i, self.figures.get(k)?.region?))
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
