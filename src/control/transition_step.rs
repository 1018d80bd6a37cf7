//! The stack's stages of a control step (`stack.rs` has the method): the gains of a change
//! under way, the order at the start of the step, the resolution over one order (or two,
//! during a transition), and the clock.

use super::controller_data::ControllerData;
use super::controller_model::ControllerModel;
use super::priority::{self, StepInput};
use super::stack::{smoothstep, Change, Stack, TransitionMethod, END_TOLERANCE};
use super::task::{Shape, TaskData};
use super::{torque_level, ControlError};

/// Stage *gains*: `K(t) = (1 − S) K_0 + S K_1` of every gain change under way.
pub(crate) fn update_gains(cd: &mut ControllerData, stack: &mut Stack) {
    for (k, change) in stack.gains.iter_mut().enumerate() {
        let Some((elapsed, duration)) = change.timing else {
            continue;
        };
        let s = smoothstep(elapsed / duration);
        let g = &mut cd.tasks[k].gains;
        for i in 0..g.kp.len() {
            g.kp[i] = (1.0 - s) * change.from_kp[i] + s * change.to_kp[i];
            g.kd[i] = (1.0 - s) * change.from_kd[i] + s * change.to_kd[i];
        }
        if elapsed + END_TOLERANCE * duration >= duration {
            change.timing = None;
        }
    }
}

/// Stage *order*: a transition that has run its duration ends (a removed task leaves the
/// order); one under way sets the activation of the task it inserts or removes.
pub(crate) fn update_order(stack: &mut Stack) {
    let Some(tr) = stack.transition else {
        return;
    };
    if !tr.is_over() {
        if let Change::Insert(k) | Change::Remove(k) = tr.change {
            stack.activation[k] = tr.weight();
        }
        return;
    }
    match tr.change {
        Change::Insert(k) => stack.activation[k] = 1.0,
        Change::Remove(k) => {
            stack.order.clone_from(&stack.before);
            stack.activation[k] = 0.0;
        }
        Change::Reorder => {}
    }
    stack.rising.fill(false);
    stack.transition = None;
}

/// Stage *resolve*: the hierarchy over the current order; during a transition first over
/// the order `A`, then over `B` with every rising task asking its intermediate desired
/// acceleration `w ẍ_c + (1 − w)(J q̈_A + J̇ q̇)` (an inserted or removed avoidance task
/// fades its activations by `w` instead, an inserted or removed null-space impedance — the
/// last level, with its own law — its share of `q̈`).
pub(crate) fn resolve_stack(
    cm: &ControllerModel,
    cd: &mut ControllerData,
    stack: &mut Stack,
    x: &StepInput,
) -> Result<(), ControlError> {
    clear_inactive(cd, stack);
    if let Some(tr) = stack.transition {
        let w = tr.weight();
        resolve_order(cm, cd, &stack.before, x)?;
        stack.qdd_a.copy_from(&cd.qdd);
        if stack.method == TransitionMethod::Blend {
            resolve_order(cm, cd, &stack.order, x)?;
            blend(cm, cd, &stack.qdd_a, w);
            return Ok(());
        }
        let faded = match tr.change {
            Change::Insert(k) | Change::Remove(k) => match cm.tasks[k].shape() {
                Shape::Avoidance => {
                    fade(&mut cd.tasks[k], w);
                    Some(k)
                }
                Shape::Impedance(_) => Some(k),
                _ => None,
            },
            _ => None,
        };
        for k in 0..cm.tasks.len() {
            if stack.rising[k] && faded != Some(k) {
                intermediate(&mut cd.tasks[k], w, &stack.qdd_a);
            }
        }
    }
    resolve_order(cm, cd, &stack.order, x)?;
    // An impedance inserted or removed (the last level, its own law): its share faded by `w`.
    if let Some(tr) = stack.transition {
        if let Change::Insert(k) | Change::Remove(k) = tr.change {
            if matches!(cm.tasks[k].shape(), Shape::Impedance(_)) {
                let w = tr.weight();
                let td = &mut cd.tasks[k];
                cd.qdd.axpy(-(1.0 - w), &td.qdd, 1.0);
                td.qdd *= w;
            }
        }
    }
    Ok(())
}

/// The hierarchy over `order`: the acceleration level (Eq. 14–17) or the torque level (47).
fn resolve_order(
    cm: &ControllerModel,
    cd: &mut ControllerData,
    order: &[usize],
    x: &StepInput,
) -> Result<(), ControlError> {
    match cm.kind {
        Some(kind) => priority::resolve(cm, cd, kind, order, x),
        None => torque_level::resolve(cm, cd, order),
    }
}

/// [`TransitionMethod::Blend`]: `q̈ = (1 − w) q̈_A + w q̈_B` (at the torque level also
/// `Σ τ = M q̈`).
fn blend(cm: &ControllerModel, cd: &mut ControllerData, qdd_a: &nalgebra::DVector<f64>, w: f64) {
    cd.qdd.axpy(1.0 - w, qdd_a, w);
    if cm.kind.is_none() {
        cd.tau_sum.gemv(1.0, &cd.dynamics.m, &cd.qdd, 0.0);
    }
}

/// `ẍ_c ← w ẍ_c + (1 − w)(J q̈_A + J̇ q̇)`.
fn intermediate(td: &mut TaskData, w: f64, qdd_a: &nalgebra::DVector<f64>) {
    for i in 0..td.command.len() {
        let jq: f64 = (0..qdd_a.len()).map(|c| td.j[(i, c)] * qdd_a[c]).sum();
        let achieved = jq + td.bias[i];
        td.command[i] = w * td.command[i] + (1.0 - w) * achieved;
    }
}

/// An avoidance task's activations scaled by `w`.
fn fade(td: &mut TaskData, w: f64) {
    if let Some(ad) = td.kind.avoidance_mut() {
        ad.h *= w;
    }
}

/// Tasks out of the order contribute nothing and report no `σ`.
fn clear_inactive(cd: &mut ControllerData, stack: &Stack) {
    for (k, td) in cd.tasks.iter_mut().enumerate() {
        if stack.activation[k] == 0.0 && stack.level(k).is_none() {
            td.qdd.fill(0.0);
            td.sigma = f64::NAN;
            td.lambda = 0.0;
        }
    }
}

/// Stage *clock*: the transition and the gain changes under way advance by the period.
pub(crate) fn advance(cm: &ControllerModel, stack: &mut Stack) {
    let Some(period) = cm.period else {
        return;
    };
    if let Some(tr) = stack.transition.as_mut() {
        tr.elapsed += period.dt;
    }
    for change in &mut stack.gains {
        if let Some((elapsed, _)) = change.timing.as_mut() {
            *elapsed += period.dt;
        }
    }
}
