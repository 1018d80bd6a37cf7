//! What an obstacle is: its parts, density, initial pose and how it moves and meets the
//! robot ([`ObstacleSpec`], [`ObstacleMode`], [`Coupling`]); the world holds them in
//! [`Obstacles`](super::obstacle_set::Obstacles).

use nalgebra::Isometry3;
use rapier3d_f64::prelude::MassProperties;

use super::region::BodyRegion;
use super::shape::ObstaclePart;
use super::SimError;

/// The normal-force law of a soft contact ([`Compliance::law`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ContactLaw {
    /// The linear spring–damper `F = max(0, k δ + c δ̇)` (`k` in N/m, `c` in N·s/m): the
    /// default; it jumps by `c δ̇` at first touch.
    KelvinVoigt,
    /// Hunt–Crossley, `F = max(0, k δⁿ (1 + c δ̇))` (`k` in N/mⁿ, `c` in s/m): starts from
    /// zero at first touch; its coefficient of restitution depends on the impact speed only,
    /// [`hunt_crossley_restitution`].
    HuntCrossley {
        /// The exponent `n` (> 0; 1.5 for Hertz's sphere on a plane, the default of a scene).
        exponent: f64,
    },
}

/// The compliance of an obstacle's surface: when set, its contacts with the robot are soft
/// tissue, a normal force of the penetration `δ` by [`ContactLaw`] and, with `friction > 0`,
/// a regularized Coulomb friction (the model: `src/sim/soft.rs`).
///
/// ```
/// use nullspace::sim::{Compliance, ContactLaw};
/// let hand = Compliance::new(75_000.0, 200.0).friction(0.5);
/// assert_eq!((hand.law, hand.friction), (ContactLaw::KelvinVoigt, 0.5));
/// assert!((hand.normal_force(1e-3, 0.0) - 75.0).abs() < 1e-12);
/// let hc = Compliance::new(2e6, 0.5).hunt_crossley(1.5);
/// assert_eq!(hc.normal_force(0.0, 1.0), 0.0); // no force at first touch
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Compliance {
    /// Contact stiffness `k`, > 0: N/m for Kelvin–Voigt (e.g. 25 000 for a chest, 25 N/mm),
    /// N/mⁿ for Hunt–Crossley.
    pub stiffness: f64,
    /// Contact damping `c`, ≥ 0: N·s/m for Kelvin–Voigt, s/m for Hunt–Crossley.
    pub damping: f64,
    /// The normal-force law; default [`ContactLaw::KelvinVoigt`].
    pub law: ContactLaw,
    /// Coulomb friction coefficient `μ` (≥ 0; default 0, no friction), regularized by a
    /// tangential spring that slips ([`FRICTION_STIFFNESS`], [`FRICTION_DAMPING`]).
    pub friction: f64,
}

/// Stiffness (N/m) of the tangential spring that regularizes soft-contact friction: a
/// contact sticks while `‖k_t s + c_t ṡ‖ ≤ μ F_n` (`s` the tangential displacement since
/// it stuck) and slips at `μ F_n` beyond; a static hold creeps by at most `μ F_n / k_t`
/// (0.1 mm per newton of friction at 10 N/mm), then not at all.
pub const FRICTION_STIFFNESS: f64 = 10_000.0;

/// Damping (N·s/m) of the tangential spring of [`FRICTION_STIFFNESS`] (ζ ≈ 0.5 with 1 kg).
pub const FRICTION_DAMPING: f64 = 100.0;

impl Compliance {
    /// Kelvin–Voigt contact of stiffness `k` (N/m) and damping `c` (N·s/m), no friction.
    pub fn new(stiffness: f64, damping: f64) -> Self {
        Self {
            stiffness,
            damping,
            law: ContactLaw::KelvinVoigt,
            friction: 0.0,
        }
    }

    /// The same stiffness and damping numbers as Hunt–Crossley's `k` (N/mⁿ) and `c` (s/m)
    /// with exponent `n`.
    pub fn hunt_crossley(mut self, exponent: f64) -> Self {
        self.law = ContactLaw::HuntCrossley { exponent };
        self
    }

    /// Coulomb friction `μ` ([`Compliance::friction`]).
    pub fn friction(mut self, mu: f64) -> Self {
        self.friction = mu;
        self
    }

    /// The normal force (N, ≥ 0) at penetration `δ` (m; none at `δ ≤ 0`) and approach rate
    /// `δ̇` (m/s, > 0 pressing in).
    pub fn normal_force(&self, delta: f64, rate: f64) -> f64 {
        if delta <= 0.0 {
            return 0.0;
        }
        let (k, c) = (self.stiffness, self.damping);
        match self.law {
            ContactLaw::KelvinVoigt => (k * delta + c * rate).max(0.0),
            ContactLaw::HuntCrossley { exponent } => {
                (k * delta.powf(exponent) * (1.0 + c * rate)).max(0.0)
            }
        }
    }

    /// The law's damping slope `∂F/∂δ̇` (N·s/m) at penetration `δ` (m): Kelvin–Voigt's `c`,
    /// Hunt–Crossley's `k δⁿ c`.
    ///
    /// ```
    /// use nullspace::sim::Compliance;
    /// assert_eq!(Compliance::new(40_000.0, 200.0).damping_slope(1e-3), 200.0);
    /// let hc = Compliance::new(1e6, 0.5).hunt_crossley(1.5);
    /// assert!((hc.damping_slope(1e-2) - 1e6 * 1e-3 * 0.5).abs() < 1e-9);
    /// ```
    pub fn damping_slope(&self, delta: f64) -> f64 {
        match self.law {
            ContactLaw::KelvinVoigt => self.damping,
            ContactLaw::HuntCrossley { exponent } => {
                self.stiffness * delta.max(0.0).powf(exponent) * self.damping
            }
        }
    }

    /// The penetration (m) at which the elastic part alone is `f` (N): `f/k`, or `(f/k)^(1/n)`.
    pub fn static_depth(&self, f: f64) -> f64 {
        let x = (f / self.stiffness).max(0.0);
        match self.law {
            ContactLaw::KelvinVoigt => x,
            ContactLaw::HuntCrossley { exponent } => x.powf(1.0 / exponent),
        }
    }

    /// Checks `k > 0`, `c ≥ 0`, `μ ≥ 0` and a Hunt–Crossley exponent `> 0`, finite.
    pub fn validate(&self) -> Result<(), SimError> {
        let ok = self.stiffness.is_finite()
            && self.stiffness > 0.0
            && self.damping.is_finite()
            && self.damping >= 0.0;
        if !ok {
            return Err(SimError::Obstacle(format!(
                "contact_stiffness must be > 0 and contact_damping >= 0, got {} and {}",
                self.stiffness, self.damping
            )));
        }
        if !(self.friction.is_finite() && self.friction >= 0.0) {
            return Err(SimError::Obstacle(format!(
                "friction must be >= 0, got {}",
                self.friction
            )));
        }
        if let ContactLaw::HuntCrossley { exponent } = self.law {
            if !(exponent.is_finite() && exponent > 0.0) {
                return Err(SimError::Obstacle(format!(
                    "contact_exponent must be > 0, got {exponent}"
                )));
            }
        }
        Ok(())
    }
}

/// The coefficient of restitution `e` of a Hunt–Crossley contact `F = k δⁿ (1 + c δ̇)` hit
/// at the normal speed `v` (m/s, > 0) by a constant reduced mass, no other force: the
/// root in `(0, 1]` of the energy balance over the contact,
///
/// `c v − ln(1 + c v) = −c e v − ln(1 − c e v)`
///
/// (from `μ δ̇ dδ̇/dδ = −k δⁿ (1 + c δ̇)`: `(μ/c²)[c δ̇ − ln(1 + c δ̇)]` changes by
/// `k δ^(n+1)/(n+1)`, back to zero at separation), which depends on `c v` only, not on `k`,
/// `n` or the masses. For a small `c v`, `e ≈ 1 − (2/3) c v`.
///
/// ```
/// use nullspace::sim::hunt_crossley_restitution;
/// assert_eq!(hunt_crossley_restitution(0.0, 1.0), 1.0);
/// let e = hunt_crossley_restitution(0.03, 1.0);
/// assert!((e - (1.0 - 0.02)).abs() < 1e-3);
/// ```
pub fn hunt_crossley_restitution(c: f64, v: f64) -> f64 {
    let a = c * v;
    if a <= 0.0 {
        return 1.0;
    }
    let lhs = a - (1.0 + a).ln();
    // g(e) = −a e − ln(1 − a e) grows with e (from 0); the root by bisection.
    let g = |e: f64| {
        let x = a * e;
        if x >= 1.0 {
            f64::INFINITY
        } else {
            -x - (1.0 - x).ln()
        }
    };
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if g(mid) < lhs {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The compliant coupling between an obstacle and its driver pose: a spring-damper pulling
/// the obstacle's centre of mass to where the driver pose puts it, and a rotational one of
/// the same natural frequency (`k_r = k · I_max / m`) on its orientation, applied as an
/// explicit force each step (stable while `√(k/m) · dt ≪ 1`: 0.03 for the forearm at 1 ms).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coupling {
    /// Translational stiffness `k` (N/m); default 1000 (the paper's contact stiffness).
    pub stiffness: f64,
    /// Damping ratio `ζ` of both springs with the obstacle's mass / largest principal
    /// inertia: `c = 2ζ√(k m)`; default 1 (critical).
    pub damping_ratio: f64,
    /// Whether gravity acts on the obstacle; default `false` (a person holds up their arm).
    pub gravity: bool,
}

impl Default for Coupling {
    fn default() -> Self {
        Self {
            stiffness: 1000.0,
            damping_ratio: 1.0,
            gravity: false,
        }
    }
}

/// How an obstacle moves and meets the robot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ObstacleMode {
    /// A dynamic body pulled towards the driver pose by a [`Coupling`]; the engine
    /// resolves its contacts with the robot's links.
    Coupled(Coupling),
    /// A loose dynamic body under gravity (e.g. resting on a link).
    Free,
    /// A virtual body that follows the driver pose exactly and collides with nothing: the
    /// obstacle of the [`IdealContact`](super::IdealContact) model.
    Virtual,
}

/// Everything needed to create an obstacle: its named parts (the one definition of its
/// geometry, drawn as is by the recording), density, initial pose and mode.
///
/// # Examples
///
/// ```
/// use nalgebra::Isometry3;
/// use nullspace::sim::{ObstacleMode, ObstaclePart, ObstacleSpec};
///
/// let table = ObstacleSpec::new("table", ObstacleMode::Free)
///     .part(ObstaclePart::cuboid("top", 0.4, 0.3, 0.02).at(Isometry3::translation(0.0, 0.0, 0.7)))
///     .density(700.0)
///     .pose(Isometry3::translation(0.8, 0.0, 0.0));
/// assert_eq!(table.parts.len(), 1);
/// assert_eq!(table.density, 700.0);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct ObstacleSpec {
    /// Name, for recording (an entity path part: no `/`).
    pub name: String,
    /// Its named shapes in the obstacle frame.
    pub parts: Vec<ObstaclePart>,
    /// Density of every part (kg/m³); default for the human parts 1000 (water).
    pub density: f64,
    /// Initial pose of the obstacle frame (and of its driver) in the world.
    pub pose: Isometry3<f64>,
    /// Dynamics and contact model.
    pub mode: ObstacleMode,
    /// Soft-tissue contact with the robot ([`Compliance`]); `None` (the default): Rapier's
    /// rigid contact.
    pub compliance: Option<Compliance>,
}

impl ObstacleSpec {
    /// An obstacle `name` without parts, density 1000 kg/m³, at the world origin.
    pub fn new(name: impl Into<String>, mode: ObstacleMode) -> Self {
        Self {
            name: name.into(),
            parts: Vec::new(),
            density: 1000.0,
            pose: Isometry3::identity(),
            mode,
            compliance: None,
        }
    }

    /// Makes the obstacle's contacts with the robot soft tissue of `compliance`.
    pub fn compliance(mut self, compliance: Compliance) -> Self {
        self.compliance = Some(compliance);
        self
    }

    /// Adds a part.
    pub fn part(mut self, part: ObstaclePart) -> Self {
        self.parts.push(part);
        self
    }

    /// Sets the density of every part (kg/m³).
    pub fn density(mut self, density: f64) -> Self {
        self.density = density;
        self
    }

    /// Sets the density so that the obstacle's mass is `mass` (kg): `mass / V`, `V` the
    /// summed volume of its parts (overlapping parts count twice). Add the parts first.
    /// A zero volume leaves a non-finite density, which [`ObstacleSpec::validate`] refuses.
    ///
    /// ```
    /// use nullspace::sim::{ObstacleMode, ObstaclePart, ObstacleSpec};
    /// let ball = ObstacleSpec::new("ball", ObstacleMode::Free)
    ///     .part(ObstaclePart::sphere("ball", 0.1))
    ///     .mass(2.0);
    /// assert!((ball.mass_properties().mass() - 2.0).abs() < 1e-12);
    /// ```
    pub fn mass(mut self, mass: f64) -> Self {
        let volume: f64 = self
            .parts
            .iter()
            .map(|p| p.mass_properties(1.0).mass())
            .sum();
        self.density = mass / volume;
        self
    }

    /// The mass properties of the obstacle in its frame: parry's of every part at
    /// [`ObstacleSpec::density`], combined (what the engine gives its body).
    pub fn mass_properties(&self) -> MassProperties {
        self.parts
            .iter()
            .map(|p| p.mass_properties(self.density))
            .sum()
    }

    /// The distinct body regions of its parts, in the order of the parts.
    pub fn regions(&self) -> Vec<BodyRegion> {
        let mut out: Vec<BodyRegion> = Vec::new();
        for r in self.parts.iter().filter_map(|p| p.region) {
            if !out.contains(&r) {
                out.push(r);
            }
        }
        out
    }

    /// Sets the initial pose of the obstacle frame in the world.
    pub fn pose(mut self, pose: Isometry3<f64>) -> Self {
        self.pose = pose;
        self
    }

    /// A human forearm (region [`BodyRegion::Forearm`]), named `forearm`, with its one part `forearm`: a capsule of radius
    /// 4 cm along z, its segment from `z = −0.26` to `z = −0.04` so that its surface ends at
    /// the wrist `z = 0` (the obstacle frame's origin; 30 cm with the caps); density
    /// 1000 kg/m³ (1.37 kg).
    pub fn forearm(pose: Isometry3<f64>, mode: ObstacleMode) -> Self {
        Self::new("forearm", mode)
            .part(
                ObstaclePart::capsule("forearm", 0.04, 0.11)
                    .at(Isometry3::translation(0.0, 0.0, -0.15))
                    .region(BodyRegion::Forearm),
            )
            .pose(pose)
    }

    /// [`ObstacleSpec::forearm`] with a hand, the part `hand`: a 9 × 2.5 × 9 cm box beyond
    /// the wrist (0.20 kg).
    pub fn forearm_and_hand(pose: Isometry3<f64>, mode: ObstacleMode) -> Self {
        Self::forearm(pose, mode).part(
            ObstaclePart::cuboid("hand", 0.045, 0.0125, 0.045)
                .at(Isometry3::translation(0.0, 0.0, 0.045))
                .region(BodyRegion::Hand),
        )
    }

    /// A human torso (region [`BodyRegion::Chest`]), named `torso`, with its one part `torso`: a capsule of radius 15 cm
    /// and cylinder length 40 cm along z, centred on the obstacle frame.
    pub fn torso(pose: Isometry3<f64>, mode: ObstacleMode) -> Self {
        Self::new("torso", mode)
            .part(ObstaclePart::capsule("torso", 0.15, 0.2).region(BodyRegion::Chest))
            .pose(pose)
    }

    /// Checks the spec: at least one part, valid shapes, part names non-empty, without `/`
    /// and unique, density > 0, coupling constants ≥ 0, compliance `k > 0`, `c ≥ 0`.
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |what: String| Err(SimError::Obstacle(format!("{}: {what}", self.name)));
        if self.parts.is_empty() {
            return bad("has no part".into());
        }
        for (i, p) in self.parts.iter().enumerate() {
            if p.name.is_empty() || p.name.contains('/') {
                return bad(format!(
                    "parts[{i}].name {:?} must be non-empty, without '/'",
                    p.name
                ));
            }
            if self.parts[..i].iter().any(|q| q.name == p.name) {
                return bad(format!("parts[{i}].name {:?} is used twice", p.name));
            }
            if !p.shape.is_valid() {
                return bad(format!("parts[{i}] ({}): sizes must be > 0", p.name));
            }
        }
        if !(self.density.is_finite() && self.density > 0.0) {
            return bad("density must be > 0".into());
        }
        if let Some(c) = &self.compliance {
            if let Err(SimError::Obstacle(e)) = c.validate() {
                return bad(e);
            }
        }
        if let ObstacleMode::Coupled(c) = self.mode {
            let ok = |x: f64| x.is_finite() && x >= 0.0;
            if !(ok(c.stiffness) && ok(c.damping_ratio)) {
                return bad("coupling stiffness and damping ratio must be >= 0".into());
            }
        }
        Ok(())
    }
}
