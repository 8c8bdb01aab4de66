//! `craneplan plan`: one planning problem (scenario, start, goal) solved by an expert
//! planner, densely validated, written as a `craneplan.trajectory/1` JSON document
//! (format in docs/TRAJECTORY_FORMAT.md).

use super::args::{QA_NAMES, parse_vector};
use super::output::write_atomic;
use super::scenario::load_scenario;
use super::{Globals, print_json};
use anyhow::{Context, Result, bail};
use craneplan::collision::CollisionChecker;
use craneplan::kinematics::ik::solve_gripper_position;
use craneplan::model::{ActuatedVector, Data};
use craneplan::planners::goals::check_goal;
use craneplan::planners::validation::{Validation, validate};
use craneplan::scene::{Obstacles, Scenario};
use craneplan_app::planning::{PlanOutcome, PlannerKind, Problem};
use nalgebra::Vector3;
use serde_json::{Value, json};
use std::path::PathBuf;
use std::process::ExitCode;

/// Version tag of the trajectory JSON; bump on incompatible changes.
pub const TRAJECTORY_FORMAT: &str = "craneplan.trajectory/1";

/// Scenario, obstacle overrides and goal: shared by `plan` and `render`.
#[derive(Debug, clap::Args)]
pub struct ProblemArgs {
    /// Scenario file, or a built-in name: none, wall, trees.
    #[arg(long, default_value = "none")]
    scenario: String,
    /// Override the wall height (m, 0.3–3.5); turns a `none` scenario into a wall one.
    #[arg(long)]
    wall_height: Option<f64>,
    /// Override the tree positions: `--tree X,Y` twice (m, world frame).
    #[arg(long, allow_hyphen_values = true)]
    tree: Vec<String>,
    /// Goal as actuated joints q1,q2,q3,q4,q7 (rad, q4 in m).
    #[arg(long, allow_hyphen_values = true, conflicts_with = "goal_xyz")]
    goal: Option<String>,
    /// Goal as a gripper position X,Y,Z (m, world frame), solved by inverse kinematics.
    #[arg(long, allow_hyphen_values = true)]
    goal_xyz: Option<String>,
    /// Rotator angle q7 for `--goal-xyz` (rad).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    q7: f64,
}

#[derive(Debug, clap::Args)]
pub struct PlanArgs {
    #[command(flatten)]
    problem: ProblemArgs,
    /// Planner: an expert (vpsto, ilqr) or a network (vpsto-net, oc-net).
    #[arg(long, value_enum)]
    planner: PlannerKind,
    /// Network file for vpsto-net / oc-net (from `craneplan train`); default: the shipped
    /// network for the scenario (assets/models/).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Random seed (planners are deterministic for a seed).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Write the trajectory JSON here (replaced atomically); otherwise print a summary.
    #[arg(long)]
    out: Option<PathBuf>,
}

/// The scenario of `a` with its command-line overrides applied, validated.
pub fn scenario_with_overrides(g: &Globals, a: &ProblemArgs) -> Result<Scenario> {
    let mut scenario = load_scenario(g, &a.scenario)?;
    if let Some(h) = a.wall_height {
        match scenario.obstacles {
            Obstacles::None | Obstacles::Wall { .. } => scenario.obstacles = Obstacles::Wall { height: h },
            Obstacles::Trees { .. } => {
                bail!("--wall-height: scenario '{}' has trees, not a wall", scenario.name)
            }
        }
    }
    if !a.tree.is_empty() {
        if a.tree.len() != 2 {
            bail!("--tree: give exactly two trees (--tree X,Y twice), got {}", a.tree.len());
        }
        if a.wall_height.is_some() {
            bail!("--tree and --wall-height cannot be combined (one obstacle kind per scenario)");
        }
        let positions = a
            .tree
            .iter()
            .map(|t| parse_vector("--tree", t, ["x", "y"]))
            .collect::<Result<Vec<[f64; 2]>>>()?;
        scenario.obstacles = Obstacles::Trees { positions };
    }
    scenario.validate(&g.model).context("scenario after command-line overrides")?;
    Ok(scenario)
}

/// The goal of `a` (or of the scenario), if one is given.
fn goal_qa(g: &Globals, a: &ProblemArgs, scenario: &Scenario) -> Result<Option<ActuatedVector>> {
    let m = &g.model;
    let start_qa = scenario.start_qa_or_default(m);
    Ok(match (&a.goal, &a.goal_xyz, scenario.goal_qa) {
        (Some(goal), _, _) => Some(ActuatedVector::from(parse_vector("--goal", goal, QA_NAMES)?)),
        (None, Some(xyz), _) => {
            let p = parse_vector("--goal-xyz", xyz, ["X", "Y", "Z"])?;
            let seed = start_qa;
            Some(solve_gripper_position(m, &Vector3::from(p), a.q7, Some(&seed)).context("--goal-xyz")?.qa)
        }
        (None, None, Some(goal)) => Some(ActuatedVector::from(goal)),
        (None, None, None) => None,
    })
}

/// A full problem from scenario and goal; without a goal, `Ok(None)`.
pub fn optional_problem(g: &Globals, a: &ProblemArgs) -> Result<(Scenario, Option<Problem>)> {
    let scenario = scenario_with_overrides(g, a)?;
    let Some(goal_qa) = goal_qa(g, a, &scenario)? else { return Ok((scenario, None)) };
    let m = &g.model;
    let start_qa = scenario.start_qa_or_default(m);
    let mut checker = CollisionChecker::new(m, &scenario.scene());
    let mut data = Data::new(m);
    let goal_gripper = check_goal(m, &mut checker, &mut data, &goal_qa).context("invalid goal")?;
    check_goal(m, &mut checker, &mut data, &start_qa).context("invalid start")?;
    Ok((scenario.clone(), Some(Problem { scenario, start_qa, goal_qa, goal_gripper })))
}

fn problem(g: &Globals, a: &ProblemArgs) -> Result<Problem> {
    match optional_problem(g, a)? {
        (_, Some(p)) => Ok(p),
        (_, None) => {
            bail!("no goal: give --goal q1,q2,q3,q4,q7 or --goal-xyz X,Y,Z (or goal_qa in the scenario)")
        }
    }
}

fn rows<const N: usize>(v: &[nalgebra::SVector<f64, N>]) -> Vec<Vec<f64>> {
    v.iter().map(|x| x.as_slice().to_vec()).collect()
}

/// The `craneplan.trajectory/1` document.
pub fn trajectory_json(planner: &str, p: &Problem, o: &PlanOutcome, v: &Validation) -> Value {
    let t = &o.trajectory;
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

pub fn plan(g: &Globals, a: &PlanArgs) -> Result<ExitCode> {
    let p = problem(g, &a.problem)?;
    let outcome = super::planners::run(g, a.planner, &p, a.seed, a.model.as_deref())?;
    let mut checker = CollisionChecker::new(&g.model, &p.scenario.scene());
    let v = validate(&g.model, &mut checker, &outcome.trajectory, &p.goal_qa);
    let doc = trajectory_json(a.planner.name(), &p, &outcome, &v);
    if let Some(out) = &a.out {
        write_atomic(out, serde_json::to_string(&doc)?.as_bytes())?;
    }
    if g.json && a.out.is_none() {
        return print_json(&doc);
    }
    println!(
        "{}: {:.2} s trajectory in {:.3} s compute, stopped: {} ({})",
        a.planner.name(),
        outcome.trajectory.duration(),
        outcome.compute_time_s,
        outcome.stop.key,
        outcome.stop.detail
    );
    println!(
        "validation ({} points): {}, min clearance {:.3} m, velocity ratio {:.2}, acceleration ratio {:.2}, goal error {:.3} m",
        v.points,
        if v.collision_free { "collision-free" } else { "IN COLLISION" },
        v.min_clearance,
        v.max_velocity_ratio,
        v.max_acceleration_ratio,
        v.goal_error
    );
    if let Some(out) = &a.out {
        println!("wrote {}", out.display());
    }
    Ok(ExitCode::SUCCESS)
}
