//! What a planned trajectory is judged by and written as — shared by `craneplan plan`
//! and the workbench, so that the GUI's metrics table and exports are the CLI's numbers:
//! the `craneplan.trajectory/1` JSON (docs/TRAJECTORY_FORMAT.md), a CSV of the samples,
//! and [`Metrics`] (dense validation plus the grapple's remaining energy).

use crate::planning::{PlanOutcome, Problem};
use craneplan::Model;
use craneplan::collision::CollisionChecker;
use craneplan::dynamics::grapple_energy;
use craneplan::model::Data;
use craneplan::planners::Trajectory;
use craneplan::planners::validation::{Validation, validate};
use serde_json::{Value, json};
use std::fmt::Write as _;

/// Version tag of the trajectory JSON; bump on incompatible changes.
pub const TRAJECTORY_FORMAT: &str = "craneplan.trajectory/1";

/// How good a trajectory is: the dense validation and the normalised energy left in the
/// swinging grapple at its last sample (0 = at rest, 1 = at rest 90° off equilibrium).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Metrics {
    pub validation: Validation,
    pub final_energy: f64,
}

impl Metrics {
    /// Validate `t` densely against `p`'s scene and limits (≈ 17 ms for 1000 points).
    pub fn of(m: &Model, p: &Problem, t: &Trajectory) -> Metrics {
        let mut checker = CollisionChecker::new(m, &p.scenario.scene());
        let validation = validate(m, &mut checker, t, &p.goal_qa);
        Metrics { validation, final_energy: final_energy(m, t) }
    }
}

/// Normalised grapple energy at the trajectory's last sample (0 for an empty one).
pub fn final_energy(m: &Model, t: &Trajectory) -> f64 {
    match (t.q.last(), t.qd.last()) {
        (Some(q), Some(qd)) => grapple_energy(m, &mut Data::new(m), q, qd).normalized,
        _ => 0.0,
    }
}

fn rows<const N: usize>(v: &[nalgebra::SVector<f64, N>]) -> Vec<Vec<f64>> {
    v.iter().map(|x| x.as_slice().to_vec()).collect()
}

/// The `craneplan.trajectory/1` document.
pub fn trajectory_json(planner: &str, p: &Problem, o: &PlanOutcome, metrics: &Metrics) -> Value {
    let t = &o.trajectory;
    let v = &metrics.validation;
    let mut doc = json!({
        "format": TRAJECTORY_FORMAT,
        "planner": planner,
        "settings": o.settings,
        "scenario": serde_json::to_value(&p.scenario).unwrap_or(Value::Null),
        "start_qa": p.start_qa.as_slice(),
        "goal_qa": p.goal_qa.as_slice(),
        "goal_gripper": p.goal_gripper.as_slice(),
        "dt": t.dt,
        "t": t.times(),
        "q": rows(&t.q),
        "qd": rows(&t.qd),
        "duration": t.duration(),
        "compute_time_s": o.compute_time_s,
        "stop_reason": o.stop.key,
        "stop_detail": o.stop.detail,
        "final_energy": metrics.final_energy,
        "validation": {
            "points": v.points,
            "collision_free": v.collision_free,
            "min_clearance": v.min_clearance,
            "max_position_violation": v.max_position_violation,
            "max_velocity_ratio": v.max_velocity_ratio,
            "max_acceleration_ratio": v.max_acceleration_ratio,
            "goal_error": v.goal_error,
        },
    });
    if let Some(u) = &t.u {
        doc["u"] = rows(u).into();
    }
    doc
}

/// The samples as CSV: header `t,q1..q7,qd1..qd7[,u1,u2,u3,u4,u7]`, one row per sample
/// (SI units; the last row's controls are empty, there being one control fewer than samples).
pub fn trajectory_csv(t: &Trajectory) -> String {
    let mut out = String::from("t");
    for i in 1..=7 {
        let _ = write!(out, ",q{i}");
    }
    for i in 1..=7 {
        let _ = write!(out, ",qd{i}");
    }
    if t.u.is_some() {
        out.push_str(",u1,u2,u3,u4,u7");
    }
    out.push('\n');
    for k in 0..t.len() {
        let _ = write!(out, "{}", k as f64 * t.dt);
        for v in t.q[k].iter().chain(t.qd[k].iter()) {
            let _ = write!(out, ",{v}");
        }
        if let Some(u) = &t.u {
            match u.get(k) {
                Some(u) => u.iter().for_each(|v| {
                    let _ = write!(out, ",{v}");
                }),
                None => out.push_str(",,,,,"),
            }
        }
        out.push('\n');
    }
    out
}
