//! Obstacles for the body regions a collaborative robot meets (ISO/TS 15066 Annex A): a
//! hand, an upper arm, a chest and a head, each one part carrying its [`BodyRegion`] (the
//! forearm is [`ObstacleSpec::forearm`]).
//!
//! Sizes and masses are those of a reference man of 75 kg and 1.75 m: the masses from
//! Winter's segment fractions of body mass (D. A. Winter, *Biomechanics and Motor Control
//! of Human Movement*, 4th ed., 2009, Table 4.1: hand 0.006, upper arm 0.028, thorax 0.216,
//! head and neck 0.081), the lengths from its segment fractions of height (Fig. 4.1: hand
//! 0.108, upper arm 0.186), breadths and depths rounded from the 50th-percentile man of
//! DIN 33402-2 (hand breadth about 8.5 cm, chest breadth 32 cm and depth 22 cm, head
//! about 20 cm across). The density of each is its mass over its shape's volume.

use nalgebra::Isometry3;

use super::obstacle::{ObstacleMode, ObstacleSpec};
use super::region::BodyRegion;
use super::shape::ObstaclePart;

/// Mass of the reference man (kg) the presets' masses are fractions of.
pub const REFERENCE_BODY_MASS: f64 = 75.0;

/// Height of the reference man (m) the presets' lengths are fractions of.
pub const REFERENCE_BODY_HEIGHT: f64 = 1.75;

impl ObstacleSpec {
    /// A hand, named `hand`, with its one part `hand` (region [`BodyRegion::Hand`]): a box
    /// 8.5 cm across (x), 3 cm thick (y) and 0.108 H = 18.9 cm long from the wrist (the
    /// obstacle frame's origin) along +z; 0.006 M = 0.45 kg.
    ///
    /// ```
    /// use nalgebra::Isometry3;
    /// use nullspace::sim::{BodyRegion, ObstacleMode, ObstacleSpec};
    /// let hand = ObstacleSpec::hand(Isometry3::identity(), ObstacleMode::Free);
    /// assert_eq!(hand.parts[0].region, Some(BodyRegion::Hand));
    /// assert!((hand.mass_properties().mass() - 0.45).abs() < 1e-9);
    /// ```
    pub fn hand(pose: Isometry3<f64>, mode: ObstacleMode) -> Self {
        let half_length = 0.5 * 0.108 * REFERENCE_BODY_HEIGHT;
        Self::new("hand", mode)
            .part(
                ObstaclePart::cuboid("hand", 0.0425, 0.015, half_length)
                    .at(Isometry3::translation(0.0, 0.0, half_length))
                    .region(BodyRegion::Hand),
            )
            .mass(0.006 * REFERENCE_BODY_MASS)
            .pose(pose)
    }

    /// An upper arm, named `upper_arm`, with its one part `upper_arm` (region
    /// [`BodyRegion::UpperArm`]): a capsule of radius 5 cm and 0.186 H = 32.6 cm overall,
    /// from the elbow (the obstacle frame's origin) along −z; 0.028 M = 2.1 kg.
    pub fn upper_arm(pose: Isometry3<f64>, mode: ObstacleMode) -> Self {
        let (radius, length) = (0.05, 0.186 * REFERENCE_BODY_HEIGHT);
        Self::new("upper_arm", mode)
            .part(
                ObstaclePart::capsule("upper_arm", radius, 0.5 * length - radius)
                    .at(Isometry3::translation(0.0, 0.0, -0.5 * length))
                    .region(BodyRegion::UpperArm),
            )
            .mass(0.028 * REFERENCE_BODY_MASS)
            .pose(pose)
    }

    /// A chest, named `chest`, with its one part `chest` (region [`BodyRegion::Chest`]): a
    /// box 22 cm deep (x, the front at `x = +0.11`), 32 cm broad (y) and 30 cm high (z),
    /// centred on the obstacle frame; the thorax's 0.216 M = 16.2 kg.
    pub fn chest(pose: Isometry3<f64>, mode: ObstacleMode) -> Self {
        Self::new("chest", mode)
            .part(ObstaclePart::cuboid("chest", 0.11, 0.16, 0.15).region(BodyRegion::Chest))
            .mass(0.216 * REFERENCE_BODY_MASS)
            .pose(pose)
    }

    /// A head, named `head`, with its one part `head` (region [`BodyRegion::Head`]): a
    /// sphere of radius 10 cm about the obstacle frame; head and neck's 0.081 M = 6.1 kg
    /// (the neck's mass is put in the sphere).
    pub fn head(pose: Isometry3<f64>, mode: ObstacleMode) -> Self {
        Self::new("head", mode)
            .part(ObstaclePart::sphere("head", 0.1).region(BodyRegion::Head))
            .mass(0.081 * REFERENCE_BODY_MASS)
            .pose(pose)
    }
}
