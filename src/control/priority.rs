//! Acceleration-level priority resolution, Eq. (14)–(17), with the singular-task treatment
//! of Eq. (30)–(31) and the null-space tasks of Eq. (23), (32), (36), (39), (41): functions
//! over the controller's model (read) and data (written).

use nalgebra::DVector;

use super::avoidance_level;
use super::config::ImpedanceVariant;
use super::controller_data::ControllerData;
use super::controller_model::ControllerModel;
use super::inverse::{Damping, InverseKind};
use super::linalg::gemm;
use super::stack::Level;
use super::task::{Impedance, NullSpaceVelocity, Shape, Spec};
use super::ControlError;

/// The state a step is taken at: `q`, `q̇`, `τ_msr` (n each).
pub(crate) struct StepInput<'a> {
    pub q: &'a DVector<f64>,
    pub qd: &'a DVector<f64>,
    pub tau_msr: &'a DVector<f64>,
}

/// `q̈_c = Σ_k q̈_kc` (Eq. 14) into `cd.qdd`, task by task in priority order, each by the
/// level of its [`Shape`]: a null-space impedance by its own law, avoidance by its weighted
/// level (`avoidance_level.rs`), every other task (the null-space velocity of Eq. 23 once its
/// `J = N_A` is built) by [`pd_level`].
/// `order` lists the active tasks by level (`stack.rs`).
pub(crate) fn resolve(
    cm: &ControllerModel,
    cd: &mut ControllerData,
    kind: InverseKind,
    order: &[usize],
    x: &StepInput,
) -> Result<(), ControlError> {
    cd.nproj.fill_with_identity();
    cd.qdd.fill(0.0);
    cd.free = cm.n;
    let mut posture_above = false;
    for (pos, &k) in order.iter().enumerate() {
        let lv = Level {
            task: k,
            first: pos == 0,
            last: pos + 1 == order.len(),
            posture_above,
        };
        let spec = &cm.tasks[k].spec;
        match (cm.tasks[k].shape(), spec) {
            (Shape::Impedance(ImpedanceVariant::Eq41), Spec::Impedance(imp)) => {
                minimal_impedance(cd, k, &imp.kd, cm.tol, x)?
            }
            (Shape::Impedance(_), Spec::Impedance(imp)) => projected_impedance(cm, cd, lv, imp, x)?,
            (Shape::Avoidance, Spec::Avoidance(av)) => avoidance_level::resolve(cd, lv, av)?,
            (Shape::NullSpaceVelocity, Spec::NullSpaceVelocity(t)) => {
                null_space_velocity(cm, cd, k, t, x.qd)?;
                pd_level(cm, cd, kind, lv, x)?;
            }
            _ => pd_level(cm, cd, kind, lv, x)?,
        }
        posture_above |= cm.singular_of(k).is_some_and(|s| s.posture.is_some());
    }
    Ok(())
}

/// Eq. (41): `q̈_2c = Z (ẍ_2c − Ż# q̇)` from the stack above (no projector after it).
fn minimal_impedance(
    cd: &mut ControllerData,
    k: usize,
    kd: &DVector<f64>,
    tol: f64,
    x: &StepInput,
) -> Result<(), ControlError> {
    let (Some(stack), Some(minimal)) = (cd.stack.as_mut(), cd.minimal.as_mut()) else {
        return Err(ControlError::Unsupported(
            "Eq. (41) workspace missing".into(),
        ));
    };
    let (above, rest) = cd.tasks.split_at_mut(k);
    let td = &mut rest[0];
    stack.stack(above);
    td.sigma = stack.projector(tol)?;
    minimal.update(&stack.ja, &stack.jadot, &cd.dynamics)?;
    minimal.command(td, kd, x.q, x.qd, &cd.dynamics.m, &mut cd.qdd);
    td.lambda = 0.0;
    td.projector.fill(0.0);
    Ok(())
}

/// Eq. (32), (36), (39): `q̈_kc = N_{k−1} ẍ_kc`, or, below the posture term of Eq. (30),
/// Eq. (14) in full, `N_{k−1} (ẍ_kc − Σ_{i<k} q̈_ic)` (`J_k = I`, `J̇_k = 0`); then the
/// implicit damping, if on.
fn projected_impedance(
    cm: &ControllerModel,
    cd: &mut ControllerData,
    lv: Level,
    imp: &Impedance,
    x: &StepInput,
) -> Result<(), ControlError> {
    let td = &mut cd.tasks[lv.task];
    let with_msr = (imp.variant == ImpedanceVariant::Eq32).then_some(x.tau_msr);
    imp.command(td.rows(), with_msr, (x.q, x.qd), &cd.dynamics);
    if lv.posture_above {
        cd.tmp_n.copy_from(&td.command);
        cd.tmp_n -= &cd.qdd;
        td.qdd.gemv(1.0, &cd.nproj, &cd.tmp_n, 0.0);
    } else {
        td.qdd.gemv(1.0, &cd.nproj, &td.command, 0.0);
    }
    cd.qdd += &td.qdd;
    if let (Some(dt), Some(implicit)) = (cm.implicit_dt, cd.implicit.as_mut()) {
        // The correction lies in the null space: book it to this task.
        cd.tmp_n.copy_from(&cd.qdd);
        cd.tmp_n -= &td.qdd;
        implicit.apply(
            dt,
            &cd.nproj,
            imp.md.as_ref(),
            &imp.bd,
            &cd.dynamics,
            &mut cd.qdd,
        )?;
        td.qdd.copy_from(&cd.qdd);
        td.qdd -= &cd.tmp_n;
    }
    td.sigma = f64::NAN;
    td.lambda = 0.0;
    td.projector.fill(0.0);
    Ok(())
}

/// Eq. (23): `J = N_A`, drift `Ṅ_A q̇`, command of the null-space velocity task from the
/// stack above; the task is then resolved like any other.
fn null_space_velocity(
    cm: &ControllerModel,
    cd: &mut ControllerData,
    k: usize,
    task: &NullSpaceVelocity,
    qd: &DVector<f64>,
) -> Result<(), ControlError> {
    let Some(stack) = cd.stack.as_mut() else {
        return Err(ControlError::Unsupported(
            "Eq. (23) workspace missing".into(),
        ));
    };
    let (above, rest) = cd.tasks.split_at_mut(k);
    stack.stack(above);
    stack.projector(cm.tol)?;
    let (na, scratch) = stack.projector_and_scratch();
    task.rows_from_stack(rest[0].rows(), na, qd, scratch);
    Ok(())
}

/// Eq. (14)–(16) for task `k`: `J̄_k = J_k N_{k−1}`,
/// `q̈_kc = J̄_k^* (ẍ_kc − J̇_k q̇ − J_k Σ_{i<k} q̈_ic)` (`*` = `†` or `#`, Eq. 52; damped
/// with `λ` of Eq. 31 for the singular task, plus the posture term of Eq. 30), then
/// `N_k = N_{k−1} − J̄_k^* J̄_k` with the undamped inverse.
fn pd_level(
    cm: &ControllerModel,
    cd: &mut ControllerData,
    kind: InverseKind,
    lv: Level,
    x: &StepInput,
) -> Result<(), ControlError> {
    let (q, qd, k) = (x.q, x.qd, lv.task);
    projected_jacobian(cd, k, lv.first);
    let treat = cm.singular_of(k);
    let m = cm.tasks[k].m;
    let damping = treat.map(|s| Damping {
        epsilon: s.epsilon,
        lambda_max: s.lambda_max,
        rows: m.min(cd.free),
    });
    let (td, work) = (&mut cd.tasks[k], &mut cd.work[k]);
    let chol = &cd.dynamics.m_chol;
    let rep = work.inv.compute(kind, &work.jbar, chol, cm.tol, damping)?;
    td.qdd.gemv(1.0, &work.inv.inv, &work.rhs, 0.0);
    if let Some(post) = treat.and_then(|s| s.posture.as_ref()) {
        // k λ N_{k−1} [−B q̇ + K (q_ds − q)], Eq. (30).
        let kl = post.k * rep.lambda;
        if kl != 0.0 {
            for i in 0..cm.n {
                cd.tmp_n[i] = -post.b[i] * qd[i] + post.stiffness[i] * (post.q_ds[i] - q[i]);
            }
            td.qdd.gemv(kl, &cd.nproj, &cd.tmp_n, 1.0);
        }
    }
    cd.qdd += &td.qdd;
    if !lv.last {
        // Nothing reads N_L: skipped for the last task.
        gemm(-1.0, &work.inv.inv_proj, &work.jbar, 1.0, &mut cd.nproj);
        td.projector.copy_from(&cd.nproj);
    }
    td.sigma = if m >= cm.n {
        rep.sigma_min_nonzero
    } else {
        rep.sigma_min
    };
    td.lambda = rep.lambda;
    cd.free = cd.free.saturating_sub(rep.rank);
    Ok(())
}

/// `J̄_k = J_k N_{k−1}` and `rhs = ẍ_kc − J̇_k q̇ − J_k Σ_{i<k} q̈_ic` of task `k` (Eq. 15).
fn projected_jacobian(cd: &mut ControllerData, k: usize, first: bool) {
    let (td, work) = (&cd.tasks[k], &mut cd.work[k]);
    work.rhs.copy_from(&td.command);
    work.rhs -= &td.bias;
    if first {
        // N_0 = I and nothing above.
        work.jbar.copy_from(&td.j);
    } else {
        gemm(1.0, &td.j, &cd.nproj, 0.0, &mut work.jbar);
        work.rhs.gemv(-1.0, &td.j, &cd.qdd, 1.0);
    }
}
