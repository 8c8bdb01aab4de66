//! `craneplan eval`: a network against the expert trajectories of a test set (thesis
//! §4.2). Every test problem is re-planned with the network through the one planner
//! dispatch (`craneplan_app::planning`), checked densely, and measured with
//! `craneplan::eval`; the report directory gets `report.md`, `metrics.csv` (every
//! per-trajectory value), `summary.json` and the figures.

use super::output::write_atomic;
use super::{Globals, print_json};
use crate::plots::{boxplot, loss, paths, trajectories};
use anyhow::{Context, Result, bail};
use craneplan::Model;
use craneplan::collision::CollisionChecker;
use craneplan::eval::{Summary, TestProblem, TestSet, TrajectoryMetrics, evaluate, to_csv};
use craneplan::generate::expert_planner;
use craneplan::generate::expert_succeeded;
use craneplan::kinematics::{forward_kinematics, gripper_position};
use craneplan::learning::dataset::{Expert, ScenarioKind};
use craneplan::learning::network::Network;
use craneplan::learning::policy::Horizon;
use craneplan::model::Data;
use craneplan::planners::ilqr::GoalTolerance;
use craneplan::planners::validation::validate;
use craneplan::planners::{RunControl, StopKind, Trajectory};
use craneplan::planning::{NetworkChoice, Planner, PlannerSettings, Problem, plan};
use craneplan::trajectory::HangingOffset;
use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::Vector3;
use serde_json::json;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// Network file from `craneplan train`; default: the shipped network for the test
    /// set's scenario and policy (assets/models/).
    #[arg(long, value_name = "FILE")]
    model: Option<PathBuf>,
    /// Test set directory (from `craneplan generate`; its expert decides the policy:
    /// vpsto → via-point net, ilqr → control net).
    #[arg(long, value_name = "DIR")]
    test: PathBuf,
    /// Report directory (created; files in it are replaced).
    #[arg(long, value_name = "DIR")]
    report: PathBuf,
    /// Evaluate only the first N problems of the test set.
    #[arg(long)]
    limit: Option<usize>,
    /// Example problems in the joint-trajectory and gripper-path figures.
    #[arg(long, default_value_t = 3)]
    examples: usize,
    /// Control net: run until the MPC's goal tolerance or CAP steps (the robustness study:
    /// 90) instead of stopping after the expert's step count (the thesis' evaluation).
    #[arg(long, value_name = "CAP")]
    until_goal: Option<usize>,
    /// Re-run the expert on the first N problems (one after the other) to time it and count
    /// its successes: the data sets do not store the expert's compute time.
    #[arg(long, default_value_t = 0, value_name = "N")]
    rerun_expert: usize,
    /// iLQR-MPC step cap for --rerun-expert (the robustness study: 90); default 150.
    #[arg(long, value_name = "STEPS")]
    expert_step_cap: Option<usize>,
    /// Worker threads for the evaluation (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Also write a Rerun recording of the example problems (the figures' `--examples`):
    /// one recording per problem, expert and net side by side (`.rrd`, replaced atomically).
    #[arg(long, value_name = "FILE")]
    rerun: Option<PathBuf>,
}

/// One evaluated problem with both trajectories: what the figures draw and what the
/// `--rerun FILE` recording holds.
#[derive(Clone, Debug)]
pub struct EvaluatedProblem {
    pub problem: TestProblem,
    /// The network's trajectory (controls included for a control net).
    pub net: Trajectory,
    /// The expert's, rebuilt from the test set (f32 storage).
    pub expert: Trajectory,
    pub metrics: TrajectoryMetrics,
}

/// The expert re-run of `--rerun-expert`.
#[derive(Clone, Debug, serde::Serialize)]
struct ExpertRerun {
    runs: usize,
    succeeded: usize,
    step_cap: Option<usize>,
    mean_compute_s: f64,
    median_compute_s: f64,
}

pub fn eval_command(ctx: &Globals, args: &EvalArgs) -> Result<ExitCode> {
    let model = &ctx.model;
    let mut set = TestSet::read(model, &args.test).context("--test")?;
    if let Some(n) = args.limit {
        if n == 0 {
            bail!("--limit must be at least 1");
        }
        set.problems.truncate(n);
    }
    let policy = set.spec.expert.policy();
    let (net, source) = load_network(args, &set)?;
    let p = set.spec.scenario.obstacle_parameters();
    if net.policy != policy.name() {
        bail!(
            "--model {source} is a {} net, but the test set {} was made by {} and needs a {} net",
            net.policy,
            args.test.display(),
            set.spec.expert.name(),
            policy.name()
        );
    }
    if net.inputs() != policy.inputs(p) {
        bail!(
            "--model {source} takes {} inputs; a {} net for the {} scenario takes {} ({p} obstacle parameters): was it trained for another scenario?",
            net.inputs(),
            policy.name(),
            set.spec.scenario.name(),
            policy.inputs(p)
        );
    }
    if args.until_goal.is_some() && set.spec.expert != Expert::Ilqr {
        bail!("--until-goal applies to control nets (an ilqr test set)");
    }
    if args.until_goal == Some(0) || args.expert_step_cap == Some(0) {
        bail!("--until-goal and --expert-step-cap must be at least 1");
    }
    std::fs::create_dir_all(&args.report)
        .with_context(|| format!("--report: cannot create {}", args.report.display()))?;
    if let Some(n) = args.threads {
        rayon::ThreadPoolBuilder::new().num_threads(n.max(1)).build_global().ok();
    }

    let bar = progress_bar(ctx.json, set.problems.len() as u64, "trajectories");
    let evaluated = evaluate_all(model, &set, &net, &source, args.until_goal, &bar)?;
    bar.finish_and_clear();
    let metrics: Vec<TrajectoryMetrics> = evaluated.iter().map(|e| e.metrics.clone()).collect();
    let summary = Summary::of(&metrics);
    let rerun = if args.rerun_expert > 0 { Some(rerun_expert(ctx, &set, args)?) } else { None };

    let dir = &args.report;
    write_atomic(&dir.join("metrics.csv"), to_csv(&metrics).as_bytes())?;
    let figures = draw_figures(model, &set, &net, args, &evaluated)?;
    let recording = match &args.rerun {
        Some(path) => {
            Some(write_recording(model, &set, &source, &examples(&evaluated, args.examples), path)?)
        }
        None => None,
    };
    let summary_json = json!({
        "model": source, "test": args.test, "scenario": set.spec.scenario.name(),
        "expert": set.spec.expert.name(), "policy": policy.name(),
        "architecture": format!("{}x{}", net.architecture().layers, net.architecture().width),
        "until_goal": args.until_goal, "crane": crane_name(ctx), "summary": summary,
        "expert_rerun": rerun, "expert_failed_in_test_set": set.expert_failed,
        "missing_shards": set.missing_shards, "figures": figures,
        "rerun": recording.as_ref().map(|r| json!({
            "out": args.rerun, "recordings": r.recordings, "runs": r.runs, "time_points": r.time_points,
        })),
    });
    write_atomic(&dir.join("summary.json"), serde_json::to_string_pretty(&summary_json)?.as_bytes())?;
    let md = report_markdown(ctx, args, &set, &net, &source, &summary, rerun.as_ref(), &figures);
    write_atomic(&dir.join("report.md"), md.as_bytes())?;

    if ctx.json {
        return print_json(&summary_json);
    }
    println!(
        "{} net {} on {} {} test problems: collision rate {:.1} % ({} of {})",
        policy.name(),
        summary_json["architecture"].as_str().unwrap_or(""),
        summary.trajectories,
        set.spec.scenario.name(),
        100.0 * summary.collision_rate,
        summary.collisions,
        summary.trajectories
    );
    if let Some(r) = summary.median_relative_duration_free {
        println!("median duration of the collision-free ones: {:.1} % of the expert's", 100.0 * r);
    }
    if policy == craneplan::learning::features::Policy::Control {
        println!(
            "median goal error {:.1} cm; limits exceeded in {} / {} / {} trajectories (joint / velocity / control)",
            100.0 * summary.median_gripper_error_m.unwrap_or(f64::NAN),
            summary.joint_violation.count,
            summary.velocity_violation.count,
            summary.control_violation.count
        );
    }
    println!("wrote {}", dir.join("report.md").display());
    if let (Some(path), Some(r)) = (&args.rerun, &recording) {
        println!("wrote {} ({} test problems, {} runs)", path.display(), r.recordings, r.runs);
    }
    Ok(ExitCode::SUCCESS)
}

/// `--rerun FILE`: per example problem a recording with its scene, the expert's
/// trajectory (from the test set) and the net's, each densely validated.
fn write_recording(
    model: &Model,
    set: &TestSet,
    source: &str,
    examples: &[&EvaluatedProblem],
    path: &std::path::Path,
) -> Result<craneplan_app::record::Summary> {
    use craneplan_app::record::{Recording, Run, save_all};
    anyhow::ensure!(!examples.is_empty(), "--rerun: no example problems (--examples 0)");
    let expert = set.spec.expert.name();
    let net = network_planner(set.spec.expert).name();
    struct Facts {
        expert: (craneplan::planners::validation::Validation, String),
        net: (craneplan::planners::validation::Validation, String),
    }
    let facts: Vec<Facts> = examples
        .iter()
        .map(|e| {
            let p = &e.problem;
            let m = &e.metrics;
            let mut checker = CollisionChecker::new(model, &p.scenario.scene());
            let expert_facts = json!({
                "test_problem": p.index, "expert": expert, "test_set": set.spec.scenario.name(),
                "expert_duration_s": p.expert_duration_s,
            });
            let net_facts = json!({
                "test_problem": p.index, "network": source,
                "net_duration_s": m.net_duration_s, "relative_duration": m.relative_duration,
                "net_compute_s": m.net_compute_s, "collided": m.collision.collided,
                "first_collision_s": m.collision.first_collision_s, "depth_m": m.collision.depth,
                "goal_gripper_error_m": m.goal.gripper, "final_energy": m.goal.energy,
            });
            let text = |v: serde_json::Value| serde_json::to_string_pretty(&v).unwrap_or_default();
            Facts {
                expert: (validate(model, &mut checker, &e.expert, &p.goal_qa), text(expert_facts)),
                net: (validate(model, &mut checker, &e.net, &p.goal_qa), text(net_facts)),
            }
        })
        .collect();
    let recordings: Vec<Recording> = examples
        .iter()
        .zip(&facts)
        .map(|(e, f)| Recording {
            name: Some(format!("test problem {}", e.problem.index)),
            scenario: &e.problem.scenario,
            runs: vec![
                Run {
                    name: expert,
                    trajectory: &e.expert,
                    goal_qa: Some(&e.problem.goal_qa),
                    validation: Some(&f.expert.0),
                    settings: Some(f.expert.1.clone()),
                },
                Run {
                    name: net,
                    trajectory: &e.net,
                    goal_qa: Some(&e.problem.goal_qa),
                    validation: Some(&f.net.0),
                    settings: Some(f.net.1.clone()),
                },
            ],
        })
        .collect();
    save_all(model, &recordings, path).context("--rerun")
}

fn progress_bar(hidden: bool, len: u64, what: &str) -> ProgressBar {
    let bar = if hidden { ProgressBar::hidden() } else { ProgressBar::new(len) };
    bar.set_style(
        ProgressStyle::with_template(&format!("{{bar:40}} {{pos}}/{{len}} {what}  {{per_sec}}  ETA {{eta}}"))
            .expect("valid template"),
    );
    bar
}

fn crane_name(ctx: &Globals) -> String {
    ctx.crane.as_ref().map_or_else(|| "shipped".to_string(), |p| p.display().to_string())
}

/// The network of `--model`, or the shipped one for the test set.
fn load_network(args: &EvalArgs, set: &TestSet) -> Result<(Network, String)> {
    let policy = set.spec.expert.policy();
    let scenario = craneplan::eval::test_set::scenario_of(set.spec.scenario, &set.problems[0].obstacles);
    let choice = match &args.model {
        Some(path) => {
            if !path.is_file() {
                bail!("--model {}: no such file", path.display());
            }
            NetworkChoice::File(path)
        }
        None => NetworkChoice::Shipped,
    };
    craneplan::planning::network_for(policy, &scenario.obstacles, choice).context("--model")
}

/// Plan every test problem with the network and measure it (problems in parallel).
fn evaluate_all(
    model: &Model,
    set: &TestSet,
    net: &Network,
    source: &str,
    until_goal: Option<usize>,
    bar: &ProgressBar,
) -> Result<Vec<EvaluatedProblem>> {
    use rayon::prelude::*;
    let hanging = HangingOffset::new(model);
    let kind = network_planner(set.spec.expert);
    set.problems
        .par_iter()
        .map(|p| {
            let horizon = match until_goal {
                Some(cap) => Horizon::UntilGoal { tolerance: GoalTolerance::default(), cap },
                None => Horizon::Steps(p.expert_steps().unwrap_or(0)),
            };
            let settings = PlannerSettings { control_horizon: Some(horizon), ..PlannerSettings::seeded(0) };
            let problem = planning_problem(model, p).with_context(|| format!("test problem {}", p.index))?;
            let out = plan(
                model,
                kind,
                &problem,
                &settings,
                NetworkChoice::Loaded(net, source),
                &RunControl::default(),
            )
            .with_context(|| format!("test problem {}", p.index))?;
            let reached = until_goal.map(|_| out.stop.kind == StopKind::GoalReached);
            let mut checker = CollisionChecker::new(model, &p.scenario.scene());
            let metrics = evaluate(model, &mut checker, p, &out.trajectory, out.compute_time_s, reached);
            bar.inc(1);
            Ok(EvaluatedProblem {
                problem: p.clone(),
                expert: p.expert_trajectory(model, &hanging, 0.02),
                net: out.trajectory,
                metrics,
            })
        })
        .collect()
}

/// The network planner that imitates the expert of a data set.
fn network_planner(expert: Expert) -> Planner {
    match expert {
        Expert::Vpsto => Planner::VpstoNet,
        Expert::Ilqr => Planner::OcNet,
    }
}

fn planning_problem(model: &Model, p: &TestProblem) -> Result<Problem> {
    Ok(Problem::new(model, p.scenario.clone(), Some(p.start_qa), p.goal_qa)?)
}

/// `--rerun-expert N`: the expert on the first N problems, one after the other, timed.
fn rerun_expert(ctx: &Globals, set: &TestSet, args: &EvalArgs) -> Result<ExpertRerun> {
    let model = &ctx.model;
    let n = args.rerun_expert.min(set.problems.len());
    let kind = expert_planner(set.spec.expert);
    let bar = progress_bar(ctx.json, n as u64, "expert re-runs");
    let (mut times, mut succeeded) = (Vec::new(), 0);
    for p in &set.problems[..n] {
        // The data set's own expert settings; the population on all cores (same result, the
        // re-run is timed).
        let mut settings = PlannerSettings::for_problem(&set.spec, p.index);
        settings.vpsto.parallel = true;
        if let Some(cap) = args.expert_step_cap {
            settings.mpc.step_cap = cap;
        }
        let problem = planning_problem(model, p).with_context(|| format!("test problem {}", p.index))?;
        let out = plan(model, kind, &problem, &settings, NetworkChoice::Shipped, &RunControl::default())
            .with_context(|| format!("expert on test problem {}", p.index))?;
        let mut checker = CollisionChecker::new(model, &p.scenario.scene());
        let v = validate(model, &mut checker, &out.trajectory, &p.goal_qa);
        let reached = kind == Planner::Vpsto || out.stop.kind == StopKind::GoalReached;
        if reached && expert_succeeded(&v) {
            succeeded += 1;
        }
        times.push(out.compute_time_s);
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok(ExpertRerun {
        runs: n,
        succeeded,
        step_cap: args.expert_step_cap,
        mean_compute_s: craneplan::eval::mean(&times).unwrap_or(f64::NAN),
        median_compute_s: craneplan::eval::median(&times).unwrap_or(f64::NAN),
    })
}

/// Example problems for the figures: collision-free ones first (as the thesis shows),
/// preferring different obstacle parameters (wall heights, layouts).
fn examples(evaluated: &[EvaluatedProblem], n: usize) -> Vec<&EvaluatedProblem> {
    let mut picked: Vec<&EvaluatedProblem> = Vec::new();
    for pass in 0..3 {
        for e in evaluated {
            if picked.len() >= n {
                return picked;
            }
            let free = !e.metrics.collision.collided;
            let new_obstacles = picked.iter().all(|p| p.problem.obstacles != e.problem.obstacles);
            let take = match pass {
                0 => free && new_obstacles,
                1 => free,
                _ => true,
            };
            if take && !picked.iter().any(|p| p.problem.index == e.problem.index) {
                picked.push(e);
            }
        }
    }
    picked
}

fn gripper_path(model: &Model, traj: &Trajectory) -> Vec<Vector3<f64>> {
    let mut data = Data::new(model);
    traj.q
        .iter()
        .map(|q| {
            forward_kinematics(model, &mut data, q);
            gripper_position(model, &data)
        })
        .collect()
}

/// Figures written, as (file name, caption).
type Figures = Vec<(String, String)>;

fn draw_figures(
    model: &Model,
    set: &TestSet,
    net: &Network,
    args: &EvalArgs,
    evaluated: &[EvaluatedProblem],
) -> Result<Figures> {
    let dir = &args.report;
    let arch = format!("{}×{}", net.architecture().layers, net.architecture().width);
    let scen = set.spec.scenario.name();
    let mut figs: Figures = Vec::new();
    let m: Vec<&TrajectoryMetrics> = evaluated.iter().map(|e| &e.metrics).collect();
    let pct = |v: f64| 100.0 * v;

    let mut add = |name: &str, caption: String, r: Result<()>| -> Result<()> {
        r?;
        figs.push((name.to_string(), caption));
        Ok(())
    };
    if let Some(model_path) = &args.model {
        let csv = model_path.with_file_name(format!(
            "{}.loss.csv",
            model_path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
        ));
        if csv.is_file() {
            let history = loss::read_csv(&csv)?;
            add(
                "loss.png",
                format!("Training and validation loss of the {arch} net (from {})", csv.display()),
                loss::draw_png(&dir.join("loss.png"), &history, &format!("{} net {arch}: loss", net.policy)),
            )?;
        }
    }
    if set.spec.expert == Expert::Vpsto {
        let free: Vec<f64> =
            m.iter().filter(|x| !x.collision.collided).filter_map(|x| x.relative_duration).map(pct).collect();
        add(
            "duration.png",
            "Duration of the collision-free net trajectories relative to the expert's (thesis Fig. 4.6)"
                .into(),
            boxplot::draw_png(
                &dir.join("duration.png"),
                &format!("{scen}: duration of collision-free net trajectories vs VP-STO"),
                "net duration / expert duration [%]",
                &[boxplot::Group::new(arch.clone(), free)],
            ),
        )?;
    } else {
        let exceeded = |f: fn(&TrajectoryMetrics) -> f64| -> Vec<f64> {
            m.iter().map(|x| f(x)).filter(|&v| v > 0.0).map(pct).collect()
        };
        add(
            "limits.png",
            "Largest limit violations, only where a limit is exceeded (thesis Fig. 4.11)".into(),
            boxplot::draw_png(
                &dir.join("limits.png"),
                &format!("{scen}: violation of limits ({arch})"),
                "violation [%] (position: of the range; speed, control: of the maximum)",
                &[
                    boxplot::Group::new("joint", exceeded(|x| x.limits.joint)),
                    boxplot::Group::new("velocity", exceeded(|x| x.limits.velocity)),
                    boxplot::Group::new("control", exceeded(|x| x.limits.control)),
                ],
            ),
        )?;
        add(
            "goal_error.png",
            "End-effector goal error (thesis Fig. 4.12)".into(),
            boxplot::draw_png(
                &dir.join("goal_error.png"),
                &format!("{scen}: end-effector goal error ({arch})"),
                "gripper distance from the goal [cm]",
                &[boxplot::Group::new(arch.clone(), m.iter().map(|x| 100.0 * x.goal.gripper).collect())],
            ),
        )?;
        add(
            "energy.png",
            "Normalised remaining energy of the grapple in the end state (thesis Fig. 4.13)".into(),
            boxplot::draw_png(
                &dir.join("energy.png"),
                &format!("{scen}: normalised remaining grapple energy ({arch})"),
                "energy (0 = at rest, 1 = at rest 90° deflected)",
                &[boxplot::Group::new(arch.clone(), m.iter().map(|x| x.goal.energy).collect())],
            ),
        )?;
        let unit = |j: usize, v: f64| if j == 3 { 100.0 * v } else { v.to_degrees() };
        let pos: Vec<boxplot::Group> = (0..7)
            .map(|j| {
                let label = format!("q{} [{}]", j + 1, if j == 3 { "cm" } else { "°" });
                boxplot::Group::new(label, m.iter().map(|x| unit(j, x.goal.position[j])).collect())
            })
            .collect();
        let vel: Vec<boxplot::Group> = (0..7)
            .map(|j| {
                let label = format!("q̇{} [{}]", j + 1, if j == 3 { "cm/s" } else { "°/s" });
                boxplot::Group::new(label, m.iter().map(|x| unit(j, x.goal.velocity[j])).collect())
            })
            .collect();
        add(
            "joint_errors.png",
            "Goal error of every joint, position (thesis Fig. 4.14)".into(),
            boxplot::draw_png(
                &dir.join("joint_errors.png"),
                &format!("{scen}: joint goal errors ({arch})"),
                "|q_end − q_goal|",
                &pos,
            ),
        )?;
        add(
            "joint_velocity_errors.png",
            "Goal error of every joint, velocity (thesis Fig. 4.14)".into(),
            boxplot::draw_png(
                &dir.join("joint_velocity_errors.png"),
                &format!("{scen}: joint end speeds ({arch})"),
                "|q̇_end|",
                &vel,
            ),
        )?;
    }
    match set.spec.scenario {
        ScenarioKind::Wall => add(
            "wall_depth.png",
            "Penetration depth into the wall, colliding trajectories (thesis Figs. 4.19, 4.24)".into(),
            boxplot::draw_png(
                &dir.join("wall_depth.png"),
                &format!("wall: collision depth ({arch})"),
                "deepest penetration into the wall [cm]",
                &[boxplot::Group::new(
                    arch.clone(),
                    m.iter().map(|x| x.collision.wall_depth).filter(|&d| d > 0.0).map(|d| 100.0 * d).collect(),
                )],
            ),
        )?,
        ScenarioKind::Trees => add(
            "overlap_volume.png",
            "Largest overlap volume of a crane body with an obstacle, colliding trajectories (thesis Fig. 4.37)"
                .into(),
            boxplot::draw_png(
                &dir.join("overlap_volume.png"),
                &format!("trees: collision volume ({arch})"),
                "overlap volume [m³]",
                &[boxplot::Group::new(
                    arch.clone(),
                    m.iter().filter(|x| x.collision.collided).map(|x| x.collision.overlap_volume).collect(),
                )],
            ),
        )?,
        ScenarioKind::None => add(
            "collision_depth.png",
            "Deepest penetration (truck), colliding trajectories".into(),
            boxplot::draw_png(
                &dir.join("collision_depth.png"),
                &format!("none: collision depth ({arch})"),
                "deepest penetration [cm]",
                &[boxplot::Group::new(
                    arch.clone(),
                    m.iter().filter(|x| x.collision.collided).map(|x| 100.0 * x.collision.depth).collect(),
                )],
            ),
        )?,
    }
    let ex = examples(evaluated, args.examples.max(1));
    let joint_examples: Vec<trajectories::Example> =
        ex.iter().map(|e| trajectories::Example { net: &e.net, expert: &e.expert }).collect();
    let which: Vec<String> = ex.iter().map(|e| e.problem.index.to_string()).collect();
    add(
        "joints.png",
        format!(
            "Joint trajectories, net (black) and expert (gray), problems {} (thesis Fig. 4.8)",
            which.join(", ")
        ),
        trajectories::draw_png(
            &dir.join("joints.png"),
            &format!("{scen}: net {arch} (black) vs expert (gray)"),
            &joint_examples,
        ),
    )?;
    let path_examples: Vec<paths::PathExample> = ex
        .iter()
        .map(|e| paths::PathExample {
            scene: e.problem.scenario.scene(),
            net: gripper_path(model, &e.net),
            expert: gripper_path(model, &e.expert),
        })
        .collect();
    add(
        "paths.png",
        format!("Gripper paths in top and side view, problems {} (thesis Fig. 4.41)", which.join(", ")),
        paths::draw_png(
            &dir.join("paths.png"),
            &format!("{scen}: gripper paths, net {arch} (black) vs expert (gray)"),
            &path_examples,
        ),
    )?;
    Ok(figs)
}

fn fmt_opt(v: Option<f64>, scale: f64, digits: usize) -> String {
    v.map_or("–".into(), |v| format!("{:.*}", digits, v * scale))
}

#[allow(clippy::too_many_arguments)]
fn report_markdown(
    ctx: &Globals,
    args: &EvalArgs,
    set: &TestSet,
    net: &Network,
    source: &str,
    s: &Summary,
    rerun: Option<&ExpertRerun>,
    figures: &Figures,
) -> String {
    let a = net.architecture();
    let t = &net.training;
    let mut md = String::new();
    let w = &mut md;
    let _ = writeln!(
        w,
        "# Evaluation: {} net {}×{} on `{}`\n",
        net.policy,
        a.layers,
        a.width,
        args.test.display()
    );
    let _ = writeln!(w, "| | |\n|---|---|");
    let _ = writeln!(
        w,
        "| model | `{source}` ({} epochs, {} train / {} validation samples split by {}, val loss {:.4e}) |",
        t.epochs, t.train_samples, t.val_samples, t.split, t.val_loss
    );
    let _ = writeln!(
        w,
        "| test set | {} ({} problems evaluated; {} expert failures left out of the set{}) |",
        set.spec.summary(),
        s.trajectories,
        set.expert_failed,
        if set.missing_shards.is_empty() {
            String::new()
        } else {
            format!("; shards {:?} not written yet", set.missing_shards)
        }
    );
    let _ = writeln!(w, "| crane | {} |", crane_name(ctx));
    let horizon = match (set.spec.expert, args.until_goal) {
        (Expert::Vpsto, _) => "one call, spline, exact time scaling (as VP-STO)".to_string(),
        (Expert::Ilqr, None) => "stopped after the expert's step count (thesis §4.2.1)".to_string(),
        (Expert::Ilqr, Some(cap)) => format!("until the MPC goal tolerance, at most {cap} steps"),
    };
    let _ = writeln!(w, "| rollout | {horizon} |");
    let _ = writeln!(w, "| validation | dense: ≥ 1000 points per trajectory, exact collision queries |");
    let _ = writeln!(w, "| code | craneplan {} |\n", craneplan::VERSION);
    let _ = writeln!(w, "## Results\n\n| metric | value |\n|---|---|");
    let _ = writeln!(
        w,
        "| collision rate | **{:.1} %** ({} of {}) |",
        100.0 * s.collision_rate,
        s.collisions,
        s.trajectories
    );
    if set.spec.scenario == ScenarioKind::Wall {
        let _ = writeln!(
            w,
            "| median depth into the wall (of {} hitting it) | {} cm |",
            s.wall_depth.count,
            fmt_opt(s.wall_depth.median, 100.0, 1)
        );
    }
    if set.spec.scenario == ScenarioKind::Trees {
        let _ = writeln!(
            w,
            "| median largest overlap volume (of {} colliding) | {} m³ |",
            s.overlap_volume.count,
            fmt_opt(s.overlap_volume.median, 1.0, 4)
        );
    }
    if set.spec.expert == Expert::Vpsto {
        let _ = writeln!(
            w,
            "| median duration of collision-free net trajectories / expert | {} % |",
            fmt_opt(s.median_relative_duration_free, 100.0, 1)
        );
    } else {
        for (name, e) in [
            ("joint", &s.joint_violation),
            ("velocity", &s.velocity_violation),
            ("control", &s.control_violation),
        ] {
            let _ = writeln!(
                w,
                "| {name} limit exceeded: trajectories, median violation | {} of {}, {} % |",
                e.count,
                s.trajectories,
                fmt_opt(e.median, 100.0, 1)
            );
        }
        let _ = writeln!(
            w,
            "| median end-effector goal error | {} cm |",
            fmt_opt(s.median_gripper_error_m, 100.0, 1)
        );
        let _ = writeln!(
            w,
            "| median normalised remaining grapple energy | {} |",
            fmt_opt(s.median_energy, 1.0, 4)
        );
        let pos: Vec<String> = (0..7)
            .map(|j| {
                fmt_opt(s.median_joint_error[j], if j == 3 { 100.0 } else { 180.0 / std::f64::consts::PI }, 2)
            })
            .collect();
        let vel: Vec<String> = (0..7)
            .map(|j| {
                fmt_opt(
                    s.median_joint_velocity_error[j],
                    if j == 3 { 100.0 } else { 180.0 / std::f64::consts::PI },
                    2,
                )
            })
            .collect();
        let _ = writeln!(w, "| median joint goal errors q1…q7 (°, q4 cm) | {} |", pos.join(" / "));
        let _ = writeln!(w, "| median joint end speeds q̇1…q̇7 (°/s, q4 cm/s) | {} |", vel.join(" / "));
        if let Some(r) = s.reached {
            let _ = writeln!(w, "| rollouts reaching the goal tolerance | {r} of {} |", s.trajectories);
        }
    }
    let _ = writeln!(
        w,
        "| net compute time per trajectory (mean) | {} ms |",
        fmt_opt(s.mean_net_compute_s, 1e3, 3)
    );
    if s.mean_net_step_s.is_some() {
        let _ =
            writeln!(w, "| net compute time per step (mean) | {} µs |", fmt_opt(s.mean_net_step_s, 1e6, 1));
    }
    match rerun {
        Some(r) => {
            let _ = writeln!(
                w,
                "| expert compute time per trajectory (re-run of {} problems; mean / median) | {:.3} s / {:.3} s |",
                r.runs, r.mean_compute_s, r.median_compute_s
            );
            let cap = r.step_cap.map_or(String::new(), |c| format!(" within {c} steps"));
            let _ = writeln!(
                w,
                "| expert success in the re-run{cap} | {} of {} ({:.1} %) |",
                r.succeeded,
                r.runs,
                100.0 * r.succeeded as f64 / r.runs.max(1) as f64
            );
        }
        None => {
            let _ = writeln!(
                w,
                "| expert compute time | not stored in the data set; measure it with `--rerun-expert N` |"
            );
        }
    }
    let _ = writeln!(
        w,
        "\nNet timings are wall times inside `craneplan eval` while problems run in parallel on all cores (see docs/PERFORMANCE.md for the single-core criterion figures). Every per-trajectory value is in `metrics.csv`; the numbers above in `summary.json`.\n"
    );
    let _ = writeln!(w, "## Figures\n");
    for (file, caption) in figures {
        let _ = writeln!(w, "**{caption}**\n\n![{caption}]({file})\n");
    }
    md
}
