//! The body regions a collaborative robot meets, with the contact limits ISO/TS 15066:2016
//! Annex A (Table A.2) gives for them: the region of an obstacle part
//! ([`ObstaclePart::region`](super::ObstaclePart::region)) sets the limits its contacts are
//! compared with in the safety figures.

/// A body region of ISO/TS 15066 Annex A.
///
/// ```
/// use nullspace::sim::BodyRegion;
/// let hand = BodyRegion::from_name("hand").unwrap();
/// assert_eq!(hand.name(), "hand");
/// assert_eq!(hand.max_force(), 140.0);
/// assert!(BodyRegion::from_name("knee").is_none());
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BodyRegion {
    /// "Hands and fingers".
    Hand,
    /// "Lower arms and wrist joints".
    Forearm,
    /// "Upper arms and elbow joints".
    UpperArm,
    /// "Chest".
    Chest,
    /// "Skull and forehead".
    Head,
}

impl BodyRegion {
    /// Every region, in the order of [`BodyRegion::NAMES`].
    pub const ALL: [BodyRegion; 5] = [
        BodyRegion::Hand,
        BodyRegion::Forearm,
        BodyRegion::UpperArm,
        BodyRegion::Chest,
        BodyRegion::Head,
    ];

    /// The names a scene file uses (`region = "…"`).
    pub const NAMES: [&'static str; 5] = ["hand", "forearm", "upper_arm", "chest", "head"];

    /// The region named `name` ([`BodyRegion::NAMES`]), if any.
    pub fn from_name(name: &str) -> Option<Self> {
        let i = Self::NAMES.iter().position(|n| *n == name)?;
        Some(Self::ALL[i])
    }

    /// The region's name in a scene file and in the summary.
    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }

    /// The maximum permissible quasi-static contact force (N) of ISO/TS 15066:2016
    /// Table A.2 (a transient contact may reach twice it): hand 140, lower arm 160, upper
    /// arm 150, chest 140, skull and forehead 130.
    pub fn max_force(self) -> f64 {
        match self {
            BodyRegion::Hand => 140.0,
            BodyRegion::Forearm => 160.0,
            BodyRegion::UpperArm => 150.0,
            BodyRegion::Chest => 140.0,
            BodyRegion::Head => 130.0,
        }
    }

    /// The maximum permissible quasi-static contact pressure (N/cm²) of ISO/TS 15066:2016
    /// Table A.2, the smallest of the region's listed locations: back of the hand 190
    /// (non-dominant), forearm muscle and arm nerve 180, deltoid muscle 190, sternum 120,
    /// temple 110 (the middle of the forehead: 130).
    pub fn max_pressure(self) -> f64 {
        match self {
            BodyRegion::Hand => 190.0,
            BodyRegion::Forearm => 180.0,
            BodyRegion::UpperArm => 190.0,
            BodyRegion::Chest => 120.0,
            BodyRegion::Head => 110.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Names and variants round-trip.
    #[test]
    fn names_round_trip() {
        for r in BodyRegion::ALL {
            assert_eq!(BodyRegion::from_name(r.name()), Some(r));
        }
    }
}
