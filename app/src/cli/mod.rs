//! Subcommands of the `craneplan` binary. Each prints a readable summary, or with
//! `--json` a machine-readable document on stdout (shapes documented in README.md).

mod args;
mod dynamics;
mod eval;
mod generate;
mod kinematics;
mod output;
mod plan;
mod planners;
#[cfg(feature = "publish")]
mod publish;
mod record;
mod render;
mod scenario;
mod sweep;
mod train;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use craneplan::Model;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, Parser)]
#[command(name = "craneplan", version, about = "Learning-based motion planning for a hydraulic timber crane")]
pub struct Cli {
    /// Crane description (crane.toml next to its URDF); defaults to the shipped crane.
    #[arg(long, global = true, value_name = "FILE")]
    crane: Option<PathBuf>,
    /// Print machine-readable JSON instead of text.
    #[arg(long, global = true)]
    json: bool,
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// World position and rotation of the DH frames 0–12 and the gripper point.
    Fk {
        /// Joint positions q1..q7 (rad, q4 in m), comma-separated.
        #[arg(long, allow_hyphen_values = true)]
        q: String,
    },
    /// Static hanging equilibrium of the grapple (q5, q6) for given actuated joints.
    Equilibrium {
        /// Actuated joints q1,q2,q3,q4,q7 (rad, q4 in m).
        #[arg(long, allow_hyphen_values = true)]
        qa: String,
    },
    /// Mass matrix, gravity, bias forces, non-actuated accelerations (4.9), one step (4.10)
    /// and the grapple's normalised energy at a state.
    Dynamics {
        /// Joint positions q1..q7 (rad, q4 in m).
        #[arg(long, allow_hyphen_values = true)]
        q: String,
        /// Joint velocities q̇1..q̇7 (rad/s, m/s); default zero.
        #[arg(long, allow_hyphen_values = true)]
        qd: Option<String>,
        /// Control input u = accelerations of q1,q2,q3,q4,q7 (rad/s², m/s²); default zero.
        #[arg(long, allow_hyphen_values = true)]
        u: Option<String>,
    },
    /// Signed distances of every crane-body/obstacle pair, collision yes/no and depth.
    Check {
        /// Scenario file, or a built-in name: none, wall, trees.
        #[arg(long)]
        scenario: String,
        /// Joint positions q1..q7; default: the scenario's start, grapple hanging.
        #[arg(long, allow_hyphen_values = true)]
        q: Option<String>,
        /// Actuated joints q1,q2,q3,q4,q7 with the grapple at its hanging equilibrium.
        #[arg(long, allow_hyphen_values = true, conflicts_with = "q")]
        qa: Option<String>,
    },
    /// Plan a motion with an expert planner (VP-STO or iLQR-MPC), validate it densely and
    /// write the trajectory JSON.
    Plan(plan::PlanArgs),
    /// Generate a data set of expert trajectories (sharded, resumable, parallel).
    Generate(generate::GenerateArgs),
    /// Draw the 3D view of a scenario (and optionally a planned path) offscreen to a PNG.
    Render(render::RenderArgs),
    /// Record expert and network trajectories for one scenario and goal (or a batch of
    /// sampled goals) into one Rerun recording (.rrd).
    Record(record::RecordArgs),
    /// Publish a scene and planned trajectories on zenoh (craneplan/scene,
    /// craneplan/trajectory/<planner>, craneplan/state/<planner>) for the viser bridge.
    #[cfg(feature = "publish")]
    Publish(publish::PublishArgs),
    /// Open the workbench (the default without a subcommand).
    Gui,
    /// Train a policy network on training shards; writes the model, a loss CSV and a loss
    /// plot, and checkpoints every epoch (continue with --resume).
    Train(train::TrainArgs),
    /// Evaluate a network against the expert trajectories of a test set: metrics CSV,
    /// Markdown report and the thesis' figures.
    Eval(eval::EvalArgs),
    /// Train and evaluate many nets: layers × width, optimisers, training-set sizes
    /// (resumable: finished cells are skipped).
    Sweep(sweep::SweepArgs),
    /// Scenario files.
    Scenario {
        #[command(subcommand)]
        action: ScenarioAction,
    },
}

#[derive(Debug, Subcommand)]
enum ScenarioAction {
    /// Check every field of a scenario file (or built-in name); non-zero exit if invalid.
    Validate {
        /// Scenario file, or a built-in name: none, wall, trees.
        file: String,
    },
}

/// Global options every subcommand may use.
pub struct Globals {
    pub model: Model,
    /// The `--crane` file, if one was given.
    pub crane: Option<PathBuf>,
    pub json: bool,
}

fn load_model(path: Option<&PathBuf>) -> Result<Model> {
    match path {
        Some(p) => Model::from_params_file(p).with_context(|| format!("loading crane {}", p.display())),
        None => Ok(Model::default_crane()),
    }
}

pub fn run(cli: Cli) -> Result<ExitCode> {
    let ctx = Globals { model: load_model(cli.crane.as_ref())?, crane: cli.crane.clone(), json: cli.json };
    let Some(command) = cli.command else { return gui(ctx) };
    match command {
        Command::Fk { q } => kinematics::fk(&ctx, &q),
        Command::Equilibrium { qa } => kinematics::equilibrium(&ctx, &qa),
        Command::Dynamics { q, qd, u } => dynamics::dynamics(&ctx, &q, qd.as_deref(), u.as_deref()),
        Command::Check { scenario, q, qa } => scenario::check(&ctx, &scenario, q.as_deref(), qa.as_deref()),
        Command::Plan(args) => plan::plan(&ctx, &args),
        Command::Generate(args) => generate::generate_cmd(&ctx, &args),
        Command::Render(args) => render::render(&ctx, &args),
        Command::Record(args) => record::record_cmd(&ctx, &args),
        #[cfg(feature = "publish")]
        Command::Publish(args) => publish::publish_cmd(&ctx, &args),
        Command::Gui => gui(ctx),
        Command::Train(args) => train::train_command(&ctx, &args),
        Command::Eval(args) => eval::eval_command(&ctx, &args),
        Command::Sweep(args) => sweep::sweep_command(&ctx, &args),
        Command::Scenario { action: ScenarioAction::Validate { file } } => scenario::validate(&ctx, &file),
    }
}

fn gui(ctx: Globals) -> Result<ExitCode> {
    craneplan_app::gui::run(ctx.model)
        .map_err(|e| anyhow::anyhow!("cannot open the workbench window: {e}"))?;
    Ok(ExitCode::SUCCESS)
}

/// Print `value` as pretty JSON.
pub fn print_json(value: &serde_json::Value) -> Result<ExitCode> {
    println!("{}", serde_json::to_string_pretty(value)?);
    Ok(ExitCode::SUCCESS)
}

/// Rows of a matrix as nested JSON arrays (row-major).
pub fn json_matrix<const R: usize, const C: usize>(m: &nalgebra::SMatrix<f64, R, C>) -> serde_json::Value {
    (0..R).map(|r| (0..C).map(|c| m[(r, c)]).collect::<Vec<_>>()).collect::<Vec<_>>().into()
}
