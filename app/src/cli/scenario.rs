//! `craneplan scenario validate` and `craneplan check`.

use super::args::{Q_NAMES, QA_NAMES, parse_vector};
use super::{Globals, print_json};
use anyhow::{Context, Result, bail};
use craneplan::collision::CollisionChecker;
use craneplan::kinematics;
use craneplan::model::{ActuatedVector, Data, JointVector};
use craneplan::scene::{BUILTIN_SCENARIOS, Obstacles, Scenario};
use serde_json::json;
use std::path::Path;
use std::process::ExitCode;

/// A scenario by built-in name (`none`, `wall`, `trees`) or by file path, validated.
pub fn load_scenario(ctx: &Globals, which: &str) -> Result<Scenario> {
    let scenario = if Path::new(which).exists() {
        Scenario::from_file(which)?
    } else if BUILTIN_SCENARIOS.contains(&which) {
        Scenario::builtin(which)?
    } else {
        bail!("no scenario file '{which}' (built-in scenarios: {})", BUILTIN_SCENARIOS.join(", "));
    };
    scenario.validate(&ctx.model).with_context(|| format!("scenario {which}"))?;
    Ok(scenario)
}

/// One line for users, e.g. "wall of height 1.50 m".
fn describe(o: &Obstacles) -> String {
    match o {
        Obstacles::None => "truck only".into(),
        Obstacles::Wall { height } => format!("wall of height {height:.2} m"),
        Obstacles::Trees { positions } => {
            let p: Vec<String> = positions.iter().map(|[x, y]| format!("({x:.2}, {y:.2})")).collect();
            format!("trees at {} m", p.join(", "))
        }
    }
}

pub fn validate(ctx: &Globals, file: &str) -> Result<ExitCode> {
    let s = load_scenario(ctx, file)?;
    if ctx.json {
        return print_json(
            &json!({"valid": true, "name": s.name, "obstacles": serde_json::to_value(&s.obstacles)?}),
        );
    }
    println!("{file}: valid scenario '{}': {}", s.name, describe(&s.obstacles));
    Ok(ExitCode::SUCCESS)
}

/// Configuration for `check`: `--q` (7 values), `--qa` (5 values, grapple hanging), or the
/// scenario's start.
fn configuration(ctx: &Globals, s: &Scenario, q: Option<&str>, qa: Option<&str>) -> Result<JointVector> {
    Ok(match (q, qa) {
        (Some(_), Some(_)) => bail!("give either --q or --qa, not both"),
        (Some(q), None) => JointVector::from(parse_vector("--q", q, Q_NAMES)?),
        (None, Some(qa)) => kinematics::hanging_configuration(
            &ctx.model,
            &ActuatedVector::from(parse_vector("--qa", qa, QA_NAMES)?),
        ),
        (None, None) => kinematics::hanging_configuration(&ctx.model, &s.start_qa_or_default(&ctx.model)),
    })
}

pub fn check(ctx: &Globals, scenario: &str, q: Option<&str>, qa: Option<&str>) -> Result<ExitCode> {
    let m = &ctx.model;
    let s = load_scenario(ctx, scenario)?;
    let q = configuration(ctx, &s, q, qa)?;
    let mut data = Data::new(m);
    let mut checker = CollisionChecker::new(m, &s.scene());
    let pairs = checker.signed_distances(m, &mut data, &q);
    let free = checker.collision_free(m, &mut data, &q);
    let (depth, _) = checker.penetration_depth(m, &mut data, &q);
    let name = |p: &craneplan::collision::PairDistance| {
        (checker.crane_bodies()[p.body].name.clone(), checker.obstacles()[p.obstacle].name.clone())
    };
    let min = pairs.iter().min_by(|a, b| a.distance.total_cmp(&b.distance));
    if ctx.json {
        let rows: Vec<_> = pairs
            .iter()
            .map(|p| {
                let (b, o) = name(p);
                json!({"body": b, "obstacle": o, "distance": p.distance,
                       "point_on_body": p.point_on_body.as_slice(), "point_on_obstacle": p.point_on_obstacle.as_slice(),
                       "normal": p.normal.as_slice()})
            })
            .collect();
        return print_json(&json!({
            "scenario": s.name, "q": q.as_slice(), "collision": !free, "depth": depth,
            "min_distance": min.map(|p| p.distance), "pairs": rows,
        }));
    }
    println!("scenario '{}', q = {:.4?}", s.name, q.as_slice());
    println!("{:<12} {:<16} {:>10}", "crane body", "obstacle", "distance [m]");
    for p in &pairs {
        let (b, o) = name(p);
        println!("{b:<12} {o:<16} {:>10.4}{}", p.distance, if p.distance < 0.0 { "  COLLISION" } else { "" });
    }
    if free {
        println!("collision-free; smallest clearance {:.3} m", min.map_or(f64::INFINITY, |p| p.distance));
    } else {
        println!("IN COLLISION: penetration depth {depth:.3} m");
    }
    Ok(ExitCode::SUCCESS)
}
