//! `craneplan dynamics`: D(q), g(q), the bias, (4.9) and one (4.10) step.

use super::args::{Q_NAMES, QD_NAMES, U_NAMES, parse_vector};
use super::{Globals, json_matrix, print_json};
use anyhow::Result;
use craneplan::dynamics;
use craneplan::model::{ActuatedVector, Data, JointVector};
use serde_json::json;
use std::process::ExitCode;

pub fn dynamics(ctx: &Globals, q: &str, qd: Option<&str>, u: Option<&str>) -> Result<ExitCode> {
    let m = &ctx.model;
    let q = JointVector::from(parse_vector("--q", q, Q_NAMES)?);
    let qd = match qd {
        Some(s) => JointVector::from(parse_vector("--qd", s, QD_NAMES)?),
        None => JointVector::zeros(),
    };
    let u = match u {
        Some(s) => ActuatedVector::from(parse_vector("--u", s, U_NAMES)?),
        None => ActuatedVector::zeros(),
    };
    let mut data = Data::new(m);
    let d = dynamics::crba(m, &mut data, &q);
    let g = dynamics::gravity(m, &mut data, &q);
    let bias = dynamics::bias(m, &mut data, &q, &qd);
    let friction = dynamics::friction(m, &qd);
    let qdd_na = dynamics::non_actuated_acceleration(m, &mut data, &q, &qd, &u);
    let next = dynamics::step(m, &mut data, &dynamics::join_state(&q, &qd), &u);
    let (next_q, next_qd) = dynamics::split_state(&next);
    let energy = dynamics::grapple_energy(m, &mut data, &q, &qd);
    if ctx.json {
        return print_json(&json!({
            "D": json_matrix(&d),
            "g": g.as_slice(),
            "bias": bias.as_slice(),
            "friction": friction.as_slice(),
            "qdd_na": qdd_na.as_slice(),
            "next": {"q": next_q.as_slice(), "qd": next_qd.as_slice()},
            "dt": m.sampling_time,
            "energy": energy.normalized,
            "energy_joules": {"kinetic": energy.kinetic, "potential": energy.potential, "reference": energy.reference},
        }));
    }
    println!("D(q) [kg m², kg m, kg]:");
    for r in 0..7 {
        let row: Vec<String> = (0..7).map(|c| format!("{:>10.3}", d[(r, c)])).collect();
        println!("  {}", row.join(" "));
    }
    let show = |name: &str, v: &[f64]| {
        let s: Vec<String> = v.iter().map(|x| format!("{x:.4}")).collect();
        println!("{name:<18} [{}]", s.join(", "));
    };
    show("g(q)", g.as_slice());
    show("C(q,q̇)q̇ + g(q)", bias.as_slice());
    show("F q̇", friction.as_slice());
    show("q̈5, q̈6 (4.9)", qdd_na.as_slice());
    show(&format!("q after {} s", m.sampling_time), next_q.as_slice());
    show(&format!("q̇ after {} s", m.sampling_time), next_qd.as_slice());
    println!(
        "grapple energy     {:.6} (normalised; {:.3} J kinetic + {:.3} J potential)",
        energy.normalized, energy.kinetic, energy.potential
    );
    Ok(ExitCode::SUCCESS)
}
