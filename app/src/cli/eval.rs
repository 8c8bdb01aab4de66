//! `craneplan eval`: a network against the expert trajectories of a test set (thesis
//! §4.2). The study is the library's ([`craneplan::eval::evaluate_test_set`],
//! [`craneplan::eval::Report`]); this command loads the set and the network, writes
//! `report.md`, `metrics.csv` (every per-trajectory value) and `summary.json` (the whole
//! report), and draws the figures.

use super::output::write_atomic;
use super::{Globals, print_json};
use crate::plots::{boxplot, loss, paths, trajectories};
use anyhow::{Context, Result, bail};
use craneplan::Model;
use craneplan::collision::CollisionChecker;
use craneplan::eval::{
    EvaluatedProblem, Figure, GoalErrors, RecordingFacts, Report, TestSet, TrajectoryMetrics,
    evaluate_test_set, example_problems, network_planner, rerun_expert,
};
use craneplan::kinematics::gripper_path;
use craneplan::learning::dataset::{Expert, ScenarioKind};
use craneplan::learning::network::Network;
use craneplan::planners::validation::validate;
use craneplan::planning::NetworkChoice;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// Network file from `craneplan train`; default: the shipped network for the test
    /// set's scenario and policy (assets/models/).
    #[arg(long, value_name = "FILE")]
    pub(super) model: Option<PathBuf>,
    /// Test set directory (from `craneplan generate`; its expert decides the policy:
    /// vpsto → via-point net, ilqr → control net).
    #[arg(long, value_name = "DIR")]
    pub(super) test: PathBuf,
    /// Report directory (created; files in it are replaced).
    #[arg(long, value_name = "DIR")]
    pub(super) report: PathBuf,
    /// Evaluate only the first N problems of the test set.
    #[arg(long)]
    pub(super) limit: Option<usize>,
    /// Example problems in the joint-trajectory and gripper-path figures.
    #[arg(long, default_value_t = 3)]
    pub(super) examples: usize,
    /// Control net: run until the MPC's goal tolerance or CAP steps (the robustness study:
    /// 90) instead of stopping after the expert's step count (the thesis' evaluation).
    #[arg(long, value_name = "CAP")]
    pub(super) until_goal: Option<usize>,
    /// Re-run the expert on the first N problems (one after the other) to time it and count
    /// its successes: the data sets do not store the expert's compute time.
    #[arg(long, default_value_t = 0, value_name = "N")]
    pub(super) rerun_expert: usize,
    /// iLQR-MPC step cap for --rerun-expert (the robustness study: 90); default 150.
    #[arg(long, value_name = "STEPS")]
    pub(super) expert_step_cap: Option<usize>,
    /// Worker threads for the evaluation (default: all cores).
    #[arg(long)]
    pub(super) threads: Option<usize>,
    /// Evaluate a hybrid planner (`vpsto-hybrid` on a vpsto test set, `oc-hybrid` on an
    /// ilqr one) instead of the network alone: every problem planned with the hybrid and
    /// with the cold expert, one after the other in the same run; the report adds their
    /// collision rates, compute-time and duration medians and ratios, and where the
    /// hybrid's results came from.
    #[arg(long, value_name = "PLANNER", value_parser = super::args::planner_parser())]
    pub(super) planner: Option<craneplan::planning::Planner>,
    /// Also write a Rerun recording of the example problems (the figures' `--examples`):
    /// one recording per problem, expert and net side by side (`.rrd`, replaced atomically).
    #[arg(long, value_name = "FILE")]
    pub(super) rerun: Option<PathBuf>,
}

/// Evaluate as `args` say and write the report folder: `craneplan eval` without its
/// message, and the evaluation of every cell of `craneplan sweep`.
pub(super) fn evaluate_to_files(ctx: &Globals, args: &EvalArgs) -> Result<Report> {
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

    let hybrid = match args.planner {
        None => None,
        Some(p) if craneplan::eval::cold_expert(p).is_none() => {
            bail!("--planner {}: not a hybrid (vpsto-hybrid or oc-hybrid)", p.name())
        }
        Some(p) if craneplan::eval::cold_expert(p).map(|c| c.name()) != Some(set.spec.expert.name()) => {
            bail!(
                "--planner {}: the test set {} was made by {}",
                p.name(),
                args.test.display(),
                set.spec.expert.name()
            )
        }
        Some(p) => Some(p),
    };
    if hybrid.is_some() && args.until_goal.is_some() {
        bail!("--until-goal applies to the control net alone, not to --planner oc-hybrid");
    }
    let bar = progress_bar(ctx.json, set.problems.len() as u64, "trajectories");
    let (evaluated, comparison) = match hybrid {
        Some(p) => {
            let (e, c) = craneplan::eval::compare_hybrid(model, &set, p, &net, &source, &|| bar.inc(1))?;
            (e, Some(c))
        }
        None => (evaluate_test_set(model, &set, &net, &source, args.until_goal, &|| bar.inc(1))?, None),
    };
    bar.finish_and_clear();
    let rerun = if args.rerun_expert > 0 {
        let n = args.rerun_expert.min(set.problems.len());
        let bar = progress_bar(ctx.json, n as u64, "expert re-runs");
        let r = rerun_expert(model, &set, n, args.expert_step_cap, &|| bar.inc(1))?;
        bar.finish_and_clear();
        Some(r)
    } else {
        None
    };
    let metrics: Vec<TrajectoryMetrics> = evaluated.iter().map(|e| e.metrics.clone()).collect();
    let mut report = Report::new(&set, &net, &source, args.until_goal, &crane_name(ctx), metrics, rerun);
    report.hybrid = comparison;

    let dir = &args.report;
    write_atomic(&dir.join("metrics.csv"), report.to_csv().as_bytes())?;
    report.figures = draw_figures(model, &set, &net, args, &evaluated)?;
    if let Some(path) = &args.rerun {
        let r = write_recording(model, &set, &source, &example_problems(&evaluated, args.examples), path)?;
        report.rerun = Some(RecordingFacts {
            out: path.clone(),
            recordings: r.recordings,
            runs: r.runs,
            time_points: r.time_points,
        });
    }
    write_atomic(&dir.join("summary.json"), report.to_json().as_bytes())?;
    write_atomic(&dir.join("report.md"), report.to_markdown().as_bytes())?;
    Ok(report)
}

pub fn eval_command(ctx: &Globals, args: &EvalArgs) -> Result<ExitCode> {
    let report = evaluate_to_files(ctx, args)?;
    if ctx.json {
        return print_json(&serde_json::to_value(&report)?);
    }
    let policy = report.expert.policy();
    let summary = &report.summary;
    let [lo, hi] = summary.collision_rate_wilson95;
    println!(
        "{} net {} on {} {} test problems: collision rate {:.1} % ({} of {}; 95 % interval {:.1}–{:.1} %)",
        policy.name(),
        report.architecture,
        summary.trajectories,
        report.scenario.name(),
        100.0 * summary.collision_rate,
        summary.collisions,
        summary.trajectories,
        100.0 * lo,
        100.0 * hi
    );
    if let Some(r) = summary.median_relative_duration_free {
        println!("median duration of the collision-free ones: {:.1} % of the expert's", 100.0 * r);
    }
    if let Some(h) = &report.hybrid {
        let f = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{x:.3}"));
        println!(
            "{} against cold {} on {} problems: collisions {} / {} (as planned / swinging; cold {} / {}), compute {} × and duration {} × the cold expert's (ratios of the medians), {} fallbacks",
            h.hybrid.planner.name(),
            h.cold.planner.name(),
            h.runs,
            h.hybrid.collisions,
            h.hybrid.swing_collisions,
            h.cold.collisions,
            h.cold.swing_collisions,
            f(h.compute_ratio_of_medians),
            f(h.duration_ratio_of_medians),
            h.stages
                .iter()
                .find(|s| s.stage == craneplan::planning::HybridStage::Fallback)
                .map_or(0, |s| s.count)
        );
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
    println!("wrote {}", args.report.join("report.md").display());
    if let Some(r) = &report.rerun {
        println!("wrote {} ({} test problems, {} runs)", r.out.display(), r.recordings, r.runs);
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
                "goal_gripper_error_m": m.goal.map(|g| g.gripper), "final_energy": m.goal.map(|g| g.energy),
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

/// Figures written.
type Figures = Vec<Figure>;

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
    let goals: Vec<&GoalErrors> = m.iter().filter_map(|x| x.goal.as_ref()).collect();
    let pct = |v: f64| 100.0 * v;

    let mut add = |name: &str, caption: String, r: Result<()>| -> Result<()> {
        r?;
        figs.push(Figure { file: name.to_string(), caption });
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
                &[boxplot::Group::new(arch.clone(), goals.iter().map(|g| 100.0 * g.gripper).collect())],
            ),
        )?;
        add(
            "energy.png",
            "Normalised remaining energy of the grapple in the end state (thesis Fig. 4.13)".into(),
            boxplot::draw_png(
                &dir.join("energy.png"),
                &format!("{scen}: normalised remaining grapple energy ({arch})"),
                "energy (0 = at rest, 1 = at rest 90° deflected)",
                &[boxplot::Group::new(arch.clone(), goals.iter().map(|g| g.energy).collect())],
            ),
        )?;
        let unit = |j: usize, v: f64| if j == 3 { 100.0 * v } else { v.to_degrees() };
        let pos: Vec<boxplot::Group> = (0..7)
            .map(|j| {
                let label = format!("q{} [{}]", j + 1, if j == 3 { "cm" } else { "°" });
                boxplot::Group::new(label, goals.iter().map(|g| unit(j, g.position[j])).collect())
            })
            .collect();
        let vel: Vec<boxplot::Group> = (0..7)
            .map(|j| {
                let label = format!("q̇{} [{}]", j + 1, if j == 3 { "cm/s" } else { "°/s" });
                boxplot::Group::new(label, goals.iter().map(|g| unit(j, g.velocity[j])).collect())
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
    let ex = example_problems(evaluated, args.examples.max(1));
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
            net: gripper_path(model, &e.net.q),
            expert: gripper_path(model, &e.expert.q),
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
