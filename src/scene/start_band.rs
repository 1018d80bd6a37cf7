//! A start outside the bounds' margin band: with `[controller.limits] position`, a joint
//! whose `q0` lies outside `[lower + margin, upper − margin]` starts with its position bound
//! violated. Not an error (the bounded solve brings it in), but never silent: a warning at
//! load and an event at `t = 0` ([`setup_warnings`](super::setup_warnings)).

use super::loaded::Scene;

/// One line per joint of `scene` whose start `q0` is outside the margin band of its
/// `[controller.limits]` (none without position bounds), joints counted from 1.
pub(super) fn start_band_warnings(scene: &Scene) -> Vec<String> {
    let Some(cfg) = scene.limits.as_ref().filter(|l| l.position) else {
        return Vec::new();
    };
    let m = cfg.margin;
    let mut out = Vec::new();
    for (i, j) in scene.model.joints.iter().enumerate() {
        let (lo, hi) = (j.limits.lower + m, j.limits.upper - m);
        let q = scene.q0[i];
        if q < lo || q > hi {
            out.push(format!(
                "limits: joint {} starts at q0 = {q:.4}, outside the margin band [{lo:.4}, {hi:.4}] \
                 ([controller.limits] margin = {m} inside the URDF limits [{:.4}, {:.4}]): its \
                 position bound is violated from the first step, the bounded solve brings it in",
                i + 1,
                j.limits.lower,
                j.limits.upper
            ));
        }
    }
    out
}
