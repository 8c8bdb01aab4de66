//! `craneplan fk` and `craneplan equilibrium`.

use super::args::{Q_NAMES, QA_NAMES, parse_vector};
use super::{Globals, json_matrix, print_json};
use anyhow::Result;
use craneplan::kinematics;
use craneplan::model::{ActuatedVector, Data, JointVector};
use serde_json::json;
use std::process::ExitCode;

pub fn fk(ctx: &Globals, q: &str) -> Result<ExitCode> {
    let q = JointVector::from(parse_vector("--q", q, Q_NAMES)?);
    let mut data = Data::new(&ctx.model);
    let frames = kinematics::dh_frames(&ctx.model, &mut data, &q);
    let gripper = kinematics::gripper_position(&ctx.model, &data);
    if ctx.json {
        let frames: Vec<_> = frames
            .iter()
            .enumerate()
            .map(|(i, f)| {
                json!({"index": i, "name": format!("K{i}"), "position": f.trans.as_slice(), "rotation": json_matrix(&f.rot)})
            })
            .collect();
        return print_json(&json!({"frames": frames, "gripper": gripper.as_slice()}));
    }
    println!("frame   x [m]     y [m]     z [m]     z-axis");
    for (i, f) in frames.iter().enumerate() {
        let z = f.rot.column(2);
        println!(
            "K{i:<4} {:>8.4}  {:>8.4}  {:>8.4}   ({:+.3}, {:+.3}, {:+.3})",
            f.trans.x, f.trans.y, f.trans.z, z.x, z.y, z.z
        );
    }
    println!("gripper {:>7.4}  {:>8.4}  {:>8.4}", gripper.x, gripper.y, gripper.z);
    Ok(ExitCode::SUCCESS)
}

pub fn equilibrium(ctx: &Globals, qa: &str) -> Result<ExitCode> {
    let qa = ActuatedVector::from(parse_vector("--qa", qa, QA_NAMES)?);
    let eq = kinematics::hanging_equilibrium(&ctx.model, &qa);
    let plumb5 = std::f64::consts::FRAC_PI_2 - qa[1] - qa[2];
    if ctx.json {
        return print_json(&json!({
            "q5": eq.q5, "q6": eq.q6,
            "plumb": {"q5": plumb5, "q6": std::f64::consts::FRAC_PI_2},
            "iterations": eq.iterations, "residual_torque": eq.residual,
        }));
    }
    println!("q5 = {:.9} rad  ({:+.3}° from plumb)", eq.q5, (eq.q5 - plumb5).to_degrees());
    println!(
        "q6 = {:.9} rad  ({:+.3}° from plumb)",
        eq.q6,
        (eq.q6 - std::f64::consts::FRAC_PI_2).to_degrees()
    );
    println!("remaining gravity torque {:.1e} N m after {} Newton steps", eq.residual, eq.iterations);
    Ok(ExitCode::SUCCESS)
}
