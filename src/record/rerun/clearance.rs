//! The link–obstacle segments of an avoidance task (or of `[recording] clearance`) in a
//! recording: `P/world/clearance`, one line strip per pair from the obstacle's closest point
//! to the link's, coloured by distance ([`clearance_color`]) and as thick as the pair is
//! active (radius 1 mm inactive to 6 mm at full activation). The distances and activations
//! themselves are the time series `plots/distance/<obstacle>` and
//! `plots/activation/<link>_<obstacle>`; the run's figures per obstacle (closest approach,
//! time closer than the safety distance) the document `P/clearance`
//! ([`clearance_markdown`]).

use crate::record::{ClearanceSegment, ObstacleClearance};

/// The per-obstacle figures of a run as a Markdown table (the summary's lines
/// `<obstacle> min distance` and `<obstacle> time < <safety> m`): the document `P/clearance`.
///
/// ```
/// use nullspace::record::{rerun::clearance_markdown, ObstacleClearance};
///
/// let c = ObstacleClearance {
///     obstacle: "forearm".into(),
///     min_distance: 0.1019,
///     time_below_safety: 0.0,
///     safety: 0.05,
/// };
/// let md = clearance_markdown(&[c]);
/// assert!(md.contains("| forearm | 0.1019 | 0.000 | 0.050 |"), "{md}");
/// ```
pub fn clearance_markdown(figures: &[ObstacleClearance]) -> String {
    let mut md = String::from(
        "| obstacle | min distance (m) | time closer than safety (s) | safety (m) |\n|---|---|---|---|\n",
    );
    for c in figures {
        md.push_str(&format!(
            "| {} | {:.4} | {:.3} | {:.3} |\n",
            c.obstacle, c.min_distance, c.time_below_safety, c.safety
        ));
    }
    md
}

/// Red at contact, through orange and yellow to green at 0.3 m and beyond.
pub fn clearance_color(distance: f64) -> [u8; 4] {
    let x = (distance / 0.3).clamp(0.0, 1.0) as f32;
    let (r, g) = if x < 0.5 {
        (1.0, 2.0 * x)
    } else {
        (2.0 - 2.0 * x, 1.0)
    };
    [(255.0 * r) as u8, (255.0 * g) as u8, 40, 255]
}

/// The segment of one pair (obstacle point, link point), its colour and radius (m).
pub(super) fn strip(s: &ClearanceSegment) -> ([[f32; 3]; 2], [u8; 4], f32) {
    let p = |v: &nalgebra::Vector3<f64>| [v.x as f32, v.y as f32, v.z as f32];
    let radius = 0.001 + 0.005 * s.activation.clamp(0.0, 1.0) as f32;
    (
        [p(&s.obstacle), p(&s.link)],
        clearance_color(s.distance),
        radius,
    )
}

/// The line strips of one send: `strips`, `colors`, `radii` flat (one per pair), `counts` per
/// snapshot.
pub(super) fn strips(
    strips: &[[[f32; 3]; 2]],
    colors: &[[u8; 4]],
    radii: &[f32],
) -> rerun::LineStrips3D {
    rerun::LineStrips3D::new(strips.iter().map(|s| s.to_vec()))
        .with_colors(
            colors
                .iter()
                .map(|c| rerun::Color::from_unmultiplied_rgba(c[0], c[1], c[2], c[3])),
        )
        .with_radii(radii.iter().copied())
}
