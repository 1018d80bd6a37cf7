//! `model`: inspect the rigid-body model of a URDF at one state, as JSON.
//!
//! `model --urdf robots/lwr4.urdf --tip tool --q=0.1,-0.2,0,0,0,0,0 [--qd ...] [--qdd ...]`

use std::process::ExitCode;

use anyhow::{bail, Context, Result};
use clap::Parser;
use nalgebra::{DMatrix, DVector};
use nullspace::dynamics::*;
use nullspace::model::RobotModel;
use serde_json::json;

/// Prints M, g, h = C q̇ + g, τ (RNEA at q̈), the tip pose, every frame's pose (each link of
/// the model, by name, with the body it is fixed on), the tip's Jacobian J (6×n, linear
/// rows then angular, base frame) and J̇ q̇ as JSON.
#[derive(Parser, Debug)]
#[command(name = "model", version, about)]
struct Args {
    /// URDF file of the robot.
    #[arg(long)]
    urdf: std::path::PathBuf,
    /// Tip link: the chain runs from the URDF's root link to it.
    #[arg(long)]
    tip: String,
    /// Joint positions, comma-separated, one per DOF (use `--q=-0.1,...` for a leading minus).
    #[arg(long, allow_hyphen_values = true)]
    q: String,
    /// Joint velocities (default zero).
    #[arg(long, allow_hyphen_values = true)]
    qd: Option<String>,
    /// Joint accelerations for τ (default zero).
    #[arg(long, allow_hyphen_values = true)]
    qdd: Option<String>,
}

fn parse_vector(name: &str, text: Option<&str>, n: usize) -> Result<DVector<f64>> {
    let Some(text) = text else {
        return Ok(DVector::zeros(n));
    };
    let values = text
        .split(',')
        .map(|s| {
            let s = s.trim();
            let v: f64 = s
                .parse()
                .with_context(|| format!("--{name}: '{s}' is not a number"))?;
            if !v.is_finite() {
                bail!("--{name}: '{s}' is not finite");
            }
            Ok(v)
        })
        .collect::<Result<Vec<f64>>>()?;
    if values.len() != n {
        bail!(
            "--{name}: {} values given, the chain has {n} degrees of freedom",
            values.len()
        );
    }
    Ok(DVector::from_vec(values))
}

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    m.row_iter().map(|r| r.iter().copied().collect()).collect()
}

/// A 3×3 rotation as nested rows.
fn rotation_rows(r: &nalgebra::Matrix3<f64>) -> Vec<Vec<f64>> {
    (0..3)
        .map(|i| (0..3).map(|k| r[(i, k)]).collect())
        .collect()
}

/// Every frame of `model` at the state of `data` (FK done): name, body, position, rotation.
fn frames(model: &RobotModel, data: &Data) -> Vec<serde_json::Value> {
    model
        .frames
        .iter()
        .enumerate()
        .map(|(f, frame)| {
            json!({
                "name": frame.name,
                "body": model.bodies[frame.body].name,
                "position": data.of_p[f].as_slice(),
                "rotation": rotation_rows(&data.of_r[f]),
            })
        })
        .collect()
}

/// Writes `text` and a newline to stdout; a closed stdout (`model ... | head`) ends quietly.
fn print_quietly(text: &str) -> Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match writeln!(out, "{text}").and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e).context("stdout"),
        _ => Ok(()),
    }
}

fn run(args: Args) -> Result<()> {
    // One line with the causes (`with_sources`), whatever the URDF error.
    let model = RobotModel::from_urdf_file(&args.urdf, &args.tip)
        .map_err(|e| anyhow::anyhow!(e.with_sources()))?;
    for w in &model.warnings {
        eprintln!("warning: {}: {w}", args.urdf.display());
    }
    let n = model.nv();
    let q = parse_vector("q", Some(&args.q), n)?;
    let qd = parse_vector("qd", args.qd.as_deref(), n)?;
    let qdd = parse_vector("qdd", args.qdd.as_deref(), n)?;
    let mut data = Data::new(&model);
    crba(&model, &mut data, &q);
    let g = gravity_torque(&model, &mut data, &q).clone();
    let h = nonlinear_effects(&model, &mut data, &q, &qd).clone();
    let tau = rnea(&model, &mut data, &q, &qd, &qdd).clone();
    forward_kinematics(&model, &mut data, &q);
    forward_kinematics_derivatives(&model, &mut data, &qd);
    let mut j = DMatrix::zeros(6, n);
    frame_jacobian(&model, &data, model.tip, &mut j);
    let jdqd = frame_bias_acceleration(&model, &data, model.tip);
    let r = data.of_r[model.tip];
    let out = json!({
        "q": q.as_slice(),
        "qd": qd.as_slice(),
        "M": rows(&data.m),
        "g": g.as_slice(),
        "h": h.as_slice(),
        "tau": tau.as_slice(),
        "tip_position": data.of_p[model.tip].as_slice(),
        "tip_rotation": rotation_rows(&r),
        "frames": frames(&model, &data),
        "J": rows(&j),
        "Jdot_qd": jdqd.as_slice(),
    });
    print_quietly(&serde_json::to_string_pretty(&out)?)
}

fn main() -> ExitCode {
    let args = match Args::try_parse() {
        Ok(a) => a,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}
