//! Acceleration-level priority resolution, Eq. (14)–(17), with the singular-task treatment
//! of Eq. (30)–(31) and the null-space tasks of Eq. (23), (32), (36), (39), (41).

use nalgebra::DVector;

use super::config::ImpedanceVariant;
use super::controller::Controller;
use super::inverse::InverseKind;
use super::linalg::gemm;
use super::nullspace::impedance_command;
use super::task::Spec;
use super::ControlError;

/// `q̈_c = Σ_k q̈_kc` (Eq. 14) into `ctrl.ws.qdd`, with
/// `q̈_kc = J̄_k^* (ẍ_kc − J̇_k q̇ − J_k Σ_{i<k} q̈_ic)`, `J̄_k = J_k N_{k−1}` (Eq. 15) and
/// `N_k = N_{k−1} − J̄_k^* J̄_k` (Eq. 16), `*` = `†` or `#` (Eq. 52). For the singular task
/// the command inverse is the damped one with `λ` of Eq. (31) and, with the posture term,
/// `q̈_kc += k λ N_{k−1} [−B q̇ + K (q_ds − q)]` (Eq. 30); the projector always uses the
/// undamped, rank-thresholded inverse.
pub(crate) fn resolve(
    ctrl: &mut Controller,
    kind: InverseKind,
    q: &DVector<f64>,
    qd: &DVector<f64>,
    tau_msr: &DVector<f64>,
) -> Result<(), ControlError> {
    let tol = ctrl.tol;
    let ws = &mut ctrl.ws;
    ws.nproj.fill_with_identity();
    ws.qdd.fill(0.0);
    let l = ctrl.tasks.len();
    for k in 0..l {
        let (above, rest) = ctrl.tasks.split_at_mut(k);
        let task = &mut rest[0];
        let work = &mut ws.work[k];
        // Take the spec out while the task is written (restored below; no allocation).
        let spec = std::mem::replace(&mut task.spec, Spec::Configuration);
        let handled: Result<bool, ControlError> = match &spec {
            Spec::Impedance {
                variant: ImpedanceVariant::Eq41,
                kd,
                ..
            } => (|| {
                let (Some(stack), Some(minimal)) = (ws.stack.as_mut(), ws.minimal.as_mut()) else {
                    return Err(ControlError::Unsupported(
                        "Eq. (41) workspace missing".into(),
                    ));
                };
                stack.stack(above);
                let sigma = stack.projector(tol)?;
                minimal.update(&stack.ja, &stack.jadot, &ws.data)?;
                minimal.command(task, kd, q, qd, &ws.data.m, &mut ws.qdd);
                task.sigma = sigma;
                Ok(true)
            })(),
            Spec::Impedance {
                variant,
                md,
                bd,
                kd,
                ..
            } => (|| {
                // Eq. (32), (36), (39): q̈_2c = N_{k−1} ẍ_2c.
                let with_msr = (*variant == ImpedanceVariant::Eq32).then_some(tau_msr);
                impedance_command(task, md.as_ref(), bd, kd, with_msr, q, qd, &ws.data);
                task.qdd.gemv(1.0, &ws.nproj, &task.command, 0.0);
                ws.qdd += &task.qdd;
                if let (Some(dt), Some(imp)) = (ctrl.implicit_dt, ws.implicit.as_mut()) {
                    // The correction lies in the null space: book it to this task.
                    ws.tmp_n.copy_from(&ws.qdd);
                    ws.tmp_n -= &task.qdd;
                    imp.apply(dt, &ws.nproj, md.as_ref(), bd, &ws.data, &mut ws.qdd)?;
                    task.qdd.copy_from(&ws.qdd);
                    task.qdd -= &ws.tmp_n;
                }
                task.sigma = f64::NAN;
                Ok(true)
            })(),
            Spec::NullSpaceVelocity => (|| {
                let Some(stack) = ws.stack.as_mut() else {
                    return Err(ControlError::Unsupported(
                        "Eq. (23) workspace missing".into(),
                    ));
                };
                stack.stack(above);
                stack.projector(tol)?;
                stack.null_space_velocity(task, qd);
                Ok(false)
            })(),
            _ => Ok(false),
        };
        task.spec = spec;
        if handled? {
            task.lambda = 0.0;
            task.projector.fill(0.0);
            continue;
        }
        // J̄_k = J_k N_{k−1}; rhs = ẍ_kc − J̇_k q̇ − J_k Σ_{i<k} q̈_ic.
        work.rhs.copy_from(&task.command);
        work.rhs -= &task.bias;
        if k == 0 {
            // N_0 = I and nothing above.
            work.jbar.copy_from(&task.j);
        } else {
            gemm(1.0, &task.j, &ws.nproj, 0.0, &mut work.jbar);
            work.rhs.gemv(-1.0, &task.j, &ws.qdd, 1.0);
        }
        let treat = ctrl.singular.as_ref().filter(|s| s.task == k);
        let damping = treat.map(|s| (s.epsilon, s.lambda_max));
        let rep = work
            .inv
            .compute(kind, &work.jbar, &ws.data.m_chol, tol, damping)?;
        task.qdd.gemv(1.0, &work.inv.inv, &work.rhs, 0.0);
        if let Some(post) = treat.and_then(|s| s.posture.as_ref()) {
            // k λ N_{k−1} [−B q̇ + K (q_ds − q)], Eq. (30).
            let kl = post.k * rep.lambda;
            if kl != 0.0 {
                for i in 0..ctrl.n {
                    ws.tmp_n[i] = -post.b[i] * qd[i] + post.stiffness[i] * (post.q_ds[i] - q[i]);
                }
                task.qdd.gemv(kl, &ws.nproj, &ws.tmp_n, 1.0);
            }
        }
        ws.qdd += &task.qdd;
        if k + 1 < l {
            // Nothing reads N_L: skipped for the last task.
            gemm(-1.0, &work.inv.inv_proj, &work.jbar, 1.0, &mut ws.nproj);
            task.projector.copy_from(&ws.nproj);
        }
        task.sigma = if task.m >= ctrl.n {
            rep.sigma_min_nonzero
        } else {
            rep.sigma_min
        };
        task.lambda = rep.lambda;
    }
    Ok(())
}
