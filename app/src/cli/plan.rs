//! `craneplan plan`: one planning problem (scenario, start, goal) solved by a planner,
//! densely validated, written as a trajectory file (`craneplan::planning::TrajectoryFile`,
//! docs/TRAJECTORY_FORMAT.md).

use super::args::{QA_NAMES, parse_vector};
use super::output::write_atomic;
use super::scenario::load_scenario;
use super::{Globals, print_json};
use anyhow::{Context, Result, bail};
use craneplan::collision::CollisionChecker;
use craneplan::kinematics::ik::solve_gripper_position;
use craneplan::model::ActuatedVector;
use craneplan::planning::{Planner, Problem, TrajectoryFile};
use craneplan::scene::{Obstacles, Scenario};
use craneplan_app::export::trajectory_csv;
use nalgebra::Vector3;
use std::path::PathBuf;
use std::process::ExitCode;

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
    /// Planner: an expert (vpsto, ilqr), a network (vpsto-net, oc-net) or a hybrid
    /// (vpsto-hybrid, oc-hybrid: the network's guess refined by its expert, validated).
    #[arg(long, value_parser = super::args::planner_parser())]
    planner: Planner,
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
    /// Also write the samples as CSV here (t, q1..q7, qd1..qd7[, u]; replaced atomically).
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Also write a Rerun recording of the run (`.rrd`; see `craneplan record`).
    #[arg(long, value_name = "FILE")]
    rerun: Option<PathBuf>,
    /// VP-STO (and the VP-STO hybrid's fallback): validate and refine against the
    /// swinging grapple, final swing energy in the refinement's cost.
    #[arg(long)]
    swing_aware: bool,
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
    let problem = Problem::new(&g.model, scenario.clone(), None, goal_qa)?;
    Ok((scenario, Some(problem)))
}

/// A trajectory file planned elsewhere, with its scenario checked against this crane.
pub fn load_trajectory(g: &Globals, path: &std::path::Path) -> Result<TrajectoryFile> {
    let file = TrajectoryFile::load(path)?;
    file.scenario.validate(&g.model).with_context(|| format!("{}: its scenario", path.display()))?;
    Ok(file)
}

pub fn problem(g: &Globals, a: &ProblemArgs) -> Result<Problem> {
    match optional_problem(g, a)? {
        (_, Some(p)) => Ok(p),
        (_, None) => {
            bail!("no goal: give --goal q1,q2,q3,q4,q7 or --goal-xyz X,Y,Z (or goal_qa in the scenario)")
        }
    }
}

pub fn plan(g: &Globals, a: &PlanArgs) -> Result<ExitCode> {
    let p = problem(g, &a.problem)?;
    let mut settings = craneplan::planning::PlannerSettings::seeded(a.seed);
    settings.vpsto.swing_aware = a.swing_aware;
    let outcome = super::planners::run_with(g, a.planner, &p, &settings, a.model.as_deref())?;
    let mut checker = CollisionChecker::new(&g.model, &p.scenario.scene());
    let metrics = outcome.metrics(&g.model, &p, &mut checker);
    let v = metrics.validation;
    let file = TrajectoryFile::new(&p, &outcome, &metrics);
    if let Some(out) = &a.out {
        file.save(out)?;
    }
    if let Some(csv) = &a.csv {
        write_atomic(csv, trajectory_csv(&outcome.trajectory).as_bytes())?;
    }
    if let Some(path) = &a.rerun {
        let run = craneplan_app::record::Run::of(a.planner.name(), &p, &outcome, &v);
        craneplan_app::record::save(&g.model, &p.scenario, &[run], path)?;
    }
    if g.json {
        // With --out the file holds the document; stdout says where it went.
        return match &a.out {
            None => print_json(&serde_json::to_value(&file)?),
            Some(out) => print_json(&serde_json::json!({
                "out": out.display().to_string(),
                "planner": a.planner.name(),
                "duration": file.duration,
                "compute_time_s": file.compute_time_s,
                "stop_reason": file.stop_reason,
                "validation": file.validation,
                "in_training_domain": outcome.in_training_domain(),
            })),
        };
    }
    println!(
        "{}: {:.2} s trajectory in {:.3} s compute, stopped: {} ({})",
        a.planner.name(),
        outcome.trajectory.duration(),
        outcome.compute_time_s,
        outcome.stop.kind.key(),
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
    match &metrics.swing {
        Ok(sw) => {
            let r = &sw.report;
            let settle = r.settle_time_s.map_or_else(
                || "does not settle within the cap".into(),
                |t| format!("settles {t:.1} s after the end"),
            );
            println!(
                "with the grapple swinging: {}, min clearance {:.3} m, max swing {:.2} rad, energy at the end {:.3}, {settle}",
                if r.collision_free { "collision-free" } else { "IN COLLISION" },
                r.min_clearance_m,
                r.max_swing_rad,
                r.final_energy,
            );
        }
        Err(e) => println!("with the grapple swinging: not replayed ({e})"),
    }
    if outcome.in_training_domain() == Some(false) {
        println!(
            "note: the problem lies outside the region the network was trained on; the plan is returned unchecked by its expert"
        );
    }
    for out in a.out.iter().chain(&a.csv).chain(&a.rerun) {
        println!("wrote {}", out.display());
    }
    Ok(ExitCode::SUCCESS)
}
