//! Soft contact that chatters: a contact region that leaves contact and touches again within
//! a step or two, again and again — what the explicit soft force does when the step is too
//! long for the body it pushes ([`SoftChatter`]).
//!
//! The soft force of a step is computed at the step's start and held over it (`soft.rs`).
//! Its damping part `c δ̇` then changes the approach speed within the step by
//! `c·dt/m · δ̇`, `m` the pair's effective mass along the normal at the contact: above
//! `c·dt/m ≈ 1` it reverses the approach within one step, the next step's force is zero
//! (separating), the body falls back, and the contact is on every other step — a force the
//! tissue does not make, an artifact of `dt`. The effective mass includes the rotation the
//! force causes, `1/m = 1/M + (r × n)ᵀ I⁻¹ (r × n)`, so a light flat body pressed off its
//! centre (the 0.45-kg hand preset: 0.13 kg at 4 cm) chatters at a damping a heavier one
//! takes. (A 1-D model of this step — held force, 4 substeps, the second-order prediction —
//! chatters at `c·dt/m = 1.49` and not at 0.89.)
//!
//! The region's returns are counted: a return is touching again after at most
//! [`CHATTER_GAP`] steps without force; [`CHATTER_RETURNS`] returns, each within
//! [`CHATTER_WINDOW`] steps of the last, report the region once
//! ([`SimWorld::soft_chatter`](super::SimWorld::soft_chatter)). A physical contact of human
//! tissue does not bounce at a few hundred hertz.

use super::obstacle_handle::ObstacleHandle;

/// Steps without force after which touching again counts as a return.
pub const CHATTER_GAP: u32 = 2;

/// Returns, each within [`CHATTER_WINDOW`] steps of the last, that report a region.
pub const CHATTER_RETURNS: u32 = 8;

/// Steps after a return within which the next one counts towards [`CHATTER_RETURNS`]; a
/// longer quiet starts the count again.
pub const CHATTER_WINDOW: u32 = 50;

/// A soft contact region that chatters ([module doc](self)), reported once when its returns
/// reach [`CHATTER_RETURNS`].
///
/// ```
/// use nullspace::sim::SoftChatter;
/// # fn report(c: &SoftChatter) -> String {
/// format!("body {} chatters: c·dt/m = {:.2}", c.body, c.damping_number)
/// # }
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SoftChatter {
    /// Model body of the link (1 = the first moving link).
    pub body: usize,
    /// The obstacle.
    pub obstacle: ObstacleHandle,
    /// The obstacle's effective mass along the normal at the contact (kg): `None` for a
    /// body that is not dynamic (a kinematic obstacle; then the robot's side counts alone).
    pub effective_mass: Option<f64>,
    /// `c·dt/m` with the obstacle's effective mass (`c` the law's damping slope `∂F/∂δ̇` at
    /// the contact: Kelvin–Voigt's `c`, Hunt–Crossley's `k δⁿ c`); 0 without a mass.
    pub damping_number: f64,
}

/// A region's return count, carried from step to step ([module doc](self)).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Returns {
    /// Steps in a row without force (0 while in contact).
    quiet: u32,
    /// Returns counted.
    count: u32,
    /// Steps since the last return.
    since: u32,
}

impl Returns {
    /// The count after a step with force (`touching`) or without, from the last step's;
    /// `true` when this step's return is the [`CHATTER_RETURNS`]-th.
    pub(crate) fn step(self, touching: bool) -> (Self, bool) {
        let since = self.since.saturating_add(1);
        if !touching {
            let quiet = self.quiet.saturating_add(1);
            return (
                Self {
                    quiet,
                    since,
                    ..self
                },
                false,
            );
        }
        let back = (1..=CHATTER_GAP).contains(&self.quiet);
        if !back {
            return (
                Self {
                    quiet: 0,
                    since,
                    ..self
                },
                false,
            );
        }
        let count = if since > CHATTER_WINDOW {
            1
        } else {
            self.count + 1
        };
        let next = Self {
            quiet: 0,
            count,
            since: 0,
        };
        (next, count == CHATTER_RETURNS)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Feeds a touching pattern; the steps at which a report comes.
    fn reports(pattern: impl Iterator<Item = bool>) -> Vec<usize> {
        let mut r = Returns::default();
        let mut out = Vec::new();
        for (i, touching) in pattern.enumerate() {
            let (next, report) = r.step(touching);
            r = next;
            if report {
                out.push(i);
            }
        }
        out
    }

    #[test]
    fn every_other_step_is_reported_once() {
        // On, off, on, off, …: the 8th return is at step 16.
        let got = reports((0..200).map(|i| i % 2 == 0));
        assert_eq!(got, vec![2 * CHATTER_RETURNS as usize]);
    }

    #[test]
    fn a_steady_contact_and_slow_bounces_are_not() {
        assert!(reports((0..1000).map(|i| i > 10)).is_empty());
        // A gap of 3 steps is not a return.
        assert!(reports((0..1000).map(|i| i % 4 == 0)).is_empty());
        // Returns 60 steps apart never add up.
        assert!(reports((0..5000).map(|i| i % 60 != 0)).is_empty());
    }
}
