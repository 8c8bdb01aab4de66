//! Subcommands of the `craneplan` binary. Each prints a readable summary, or with
//! `--json` a machine-readable document on stdout (shapes documented in README.md).

mod args;
mod kinematics;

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
    command: Command,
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
}

/// Global options every subcommand may use.
pub struct Context_ {
    pub model: Model,
    pub json: bool,
}

fn load_model(path: Option<&PathBuf>) -> Result<Model> {
    match path {
        Some(p) => Model::from_params_file(p).with_context(|| format!("loading crane {}", p.display())),
        None => Ok(Model::default_crane()),
    }
}

pub fn run(cli: Cli) -> Result<ExitCode> {
    let ctx = Context_ { model: load_model(cli.crane.as_ref())?, json: cli.json };
    match cli.command {
        Command::Fk { q } => kinematics::fk(&ctx, &q),
        Command::Equilibrium { qa } => kinematics::equilibrium(&ctx, &qa),
    }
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
