//! `craneplan record`: expert and network trajectories for one scenario and goal (or a
//! seeded batch of sampled goals) in one Rerun recording (layout in
//! [`craneplan_app::record`]).

use super::plan::{ProblemArgs, problem, scenario_with_overrides};
use super::{Globals, print_json};
use anyhow::{Context, Result, bail};
use craneplan::collision::CollisionChecker;
use craneplan::planners::RunControl;
use craneplan::planners::goals::GoalSampler;
use craneplan::planners::validation::Validation;
use craneplan::planning::{NetworkChoice, PlanOutcome, Planner, PlannerSettings, Problem, plan};
use craneplan_app::record::{self, Run};
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct RecordArgs {
    #[command(flatten)]
    problem: ProblemArgs,
    /// Planners to record, comma-separated. A network without a shipped net for the
    /// scenario (and no --via-point-model / --control-model) is skipped with a note.
    #[arg(long, value_parser = super::args::planner_parser(), value_delimiter = ',', default_value = "vpsto,ilqr,vpsto-net,oc-net")]
    planners: Vec<Planner>,
    /// Record trajectory files planned elsewhere instead of planning (`--trajectory FILE`
    /// once per file; all of one scenario): each file is one run, named by its planner.
    #[arg(long, value_name = "FILE", conflicts_with = "goals")]
    trajectory: Vec<PathBuf>,
    /// Record a batch instead: this many goals sampled in the scenario's work area (seeded
    /// by --seed; the goal options are then not used).
    #[arg(long, value_name = "N")]
    goals: Option<usize>,
    /// Seed of the experts and of the goal sampler.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Via-point network for vpsto-net (default: the shipped one).
    #[arg(long, value_name = "FILE")]
    via_point_model: Option<PathBuf>,
    /// Control network for oc-net (default: the shipped one).
    #[arg(long, value_name = "FILE")]
    control_model: Option<PathBuf>,
    /// The recording to write (`.rrd`, replaced atomically).
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
}

/// Largest batch `--goals` accepts (each goal runs every planner).
const MAX_GOALS: usize = 200;

struct Recorded {
    name: String,
    kind: Planner,
    goal: usize,
    problem: Problem,
    outcome: PlanOutcome,
    validation: Validation,
}

/// `--trajectory`: the files as recorded runs.
fn recorded_files(g: &Globals, paths: &[PathBuf]) -> Result<Vec<Recorded>> {
    let mut recorded: Vec<Recorded> = Vec::new();
    for (k, path) in paths.iter().enumerate() {
        let f = super::plan::load_trajectory(g, path)?;
        if let Some(first) = recorded.first()
            && first.problem.scenario != f.scenario
        {
            bail!(
                "--trajectory {}: another scenario than {} ('{}')",
                path.display(),
                paths[0].display(),
                first.problem.scenario.name
            );
        }
        let base = f.planner.name();
        let taken = recorded.iter().filter(|r| r.kind == f.planner).count();
        let name = if taken == 0 { base.to_string() } else { format!("{base}-{}", taken + 1) };
        recorded.push(Recorded {
            name,
            kind: f.planner,
            goal: k,
            problem: f.problem(),
            outcome: f.outcome(),
            validation: f.validation.planned,
        });
    }
    Ok(recorded)
}

pub fn record_cmd(g: &Globals, a: &RecordArgs) -> Result<ExitCode> {
    let m = &g.model;
    if !a.trajectory.is_empty() {
        let recorded = recorded_files(g, &a.trajectory)?;
        return write_recording(g, a, &recorded, Vec::new());
    }
    let mut planners: Vec<Planner> = Vec::new();
    for p in &a.planners {
        if !planners.contains(p) {
            planners.push(*p);
        }
    }
    if planners.is_empty() {
        bail!("--planners: name at least one planner");
    }
    let problems: Vec<Problem> = match a.goals {
        None => vec![problem(g, &a.problem)?],
        Some(0) => bail!("--goals: give at least 1"),
        Some(n) if n > MAX_GOALS => bail!("--goals: at most {MAX_GOALS} per recording, got {n}"),
        Some(n) => {
            let scenario = scenario_with_overrides(g, &a.problem)?;
            let mut sampler = GoalSampler::new(m, &scenario.scene(), a.seed);
            (0..n)
                .map(|_| -> Result<Problem> {
                    let goal_qa = sampler.sample().context("sampling goals")?;
                    Ok(Problem::new(m, scenario.clone(), None, goal_qa)?)
                })
                .collect::<Result<_>>()?
        }
    };
    let scenario = problems[0].scenario.clone();
    let mut checker = CollisionChecker::new(m, &scenario.scene());
    let settings = PlannerSettings::seeded(a.seed);
    let mut recorded = Vec::new();
    let mut skipped = Vec::new();
    for (k, p) in problems.iter().enumerate() {
        for &kind in &planners {
            let network = match kind {
                Planner::VpstoNet | Planner::VpstoHybrid => a.via_point_model.as_deref(),
                Planner::OcNet | Planner::OcHybrid => a.control_model.as_deref(),
                _ => None,
            }
            .map_or(NetworkChoice::Shipped, NetworkChoice::File);
            let shipped = matches!(network, NetworkChoice::Shipped);
            let outcome = match plan(m, kind, p, &settings, network, &RunControl::default()) {
                Ok(o) => o,
                // A net not shipped for the scenario is not a failure of the recording.
                Err(e) if kind.policy().is_some() && shipped => {
                    if k == 0 || a.goals.is_none() {
                        skipped.push(json!({ "planner": kind.name(), "reason": format!("{e:#}") }));
                    }
                    continue;
                }
                Err(e) => return Err(anyhow::Error::new(e).context(format!("planner {}", kind.name()))),
            };
            if outcome.trajectory.is_empty() {
                skipped.push(json!({ "planner": kind.name(), "goal": k, "reason": "empty trajectory" }));
                continue;
            }
            let validation = outcome.validation(m, p, &mut checker);
            let name = match a.goals {
                None => kind.name().to_string(),
                Some(_) => format!("{}-g{:02}", kind.name(), k),
            };
            recorded.push(Recorded { name, kind, goal: k, problem: p.clone(), outcome, validation });
        }
    }
    if recorded.is_empty() {
        bail!("nothing to record: every planner was skipped ({})", serde_json::Value::from(skipped));
    }
    write_recording(g, a, &recorded, skipped)
}

/// Write the recording of `recorded` and report it.
fn write_recording(
    g: &Globals,
    a: &RecordArgs,
    recorded: &[Recorded],
    skipped: Vec<serde_json::Value>,
) -> Result<ExitCode> {
    let m = &g.model;
    let scenario = &recorded[0].problem.scenario;
    let runs: Vec<Run> =
        recorded.iter().map(|r| Run::of(&r.name, &r.problem, &r.outcome, &r.validation)).collect();
    let summary = record::save(m, scenario, &runs, &a.out)?;
    let doc = json!({
        "out": a.out.display().to_string(),
        "scenario": scenario.name,
        "time_points": summary.time_points,
        "runs": recorded.iter().map(|r| json!({
            "name": r.name, "planner": r.kind.name(), "goal": r.goal,
            "goal_qa": r.problem.goal_qa.as_slice(),
            "samples": r.outcome.trajectory.len(), "duration": r.outcome.trajectory.duration(),
            "collision_free": r.validation.collision_free,
        })).collect::<Vec<_>>(),
        "skipped": skipped,
    });
    if g.json {
        return print_json(&doc);
    }
    for r in recorded {
        println!(
            "{}: {:.2} s, {} samples, {}",
            r.name,
            r.outcome.trajectory.duration(),
            r.outcome.trajectory.len(),
            if r.validation.collision_free { "collision-free" } else { "IN COLLISION" }
        );
    }
    for s in &skipped {
        println!("skipped {}: {}", s["planner"].as_str().unwrap_or("?"), s["reason"].as_str().unwrap_or("?"));
    }
    println!("wrote {} ({} runs, {} time points)", a.out.display(), summary.runs, summary.time_points);
    Ok(ExitCode::SUCCESS)
}
