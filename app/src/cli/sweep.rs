//! `craneplan sweep`: the studies of thesis §4.2 over many trainings — net size (layers ×
//! width, Tables 4.4–4.8), optimiser (Adam vs SGD, Fig. 4.4) and amount of training data
//! (Fig. 4.9). Every cell is one training and, with `--test`, one evaluation, done
//! in-process by the code of `craneplan train` and `craneplan eval`, so that a cell's
//! files are exactly what the two documented commands give; a finished cell (its model,
//! its `summary.json`, read back as a [`Report`]) is skipped, and an interrupted
//! training resumes from its checkpoint, so re-running the same command continues a
//! sweep. The result is `sweep.md` (tables in the thesis' layout), `sweep.json`, the
//! loss curves of every cell in one figure and, with a test set, box plots across the
//! cells.

use super::eval::{EvalArgs, evaluate_to_files};
use super::output::write_atomic;
use super::train::{DEFAULT_LEARNING_RATE, OptimizerArg, Policy, TrainArgs, train_to_files};
use super::{Globals, print_json};
use crate::plots::{boxplot, loss};
use anyhow::{Context, Result, bail};
use clap::ValueEnum as _;
use craneplan::eval::{Report, TrajectoryMetrics};
use craneplan::generate::read_safetensors_metadata;
use craneplan::learning::dataset::{DatasetDir, Expert, ScenarioKind};
use craneplan::learning::{EpochStats, TrainingInfo};
use serde_json::json;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct SweepArgs {
    /// Training data set (from `craneplan generate`).
    #[arg(long, value_name = "DIR")]
    data: PathBuf,
    /// Test set to evaluate every cell on (optional: loss-only studies need none).
    #[arg(long, value_name = "DIR")]
    test: Option<PathBuf>,
    /// Output folder (created; re-running the command continues the sweep in it).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Hidden layers, comma-separated.
    #[arg(long, default_value = "1,2,3", value_delimiter = ',')]
    layers: Vec<usize>,
    /// Units per hidden layer, comma-separated.
    #[arg(long, default_value = "32,128,512", value_delimiter = ',')]
    widths: Vec<usize>,
    /// Optimisers, comma-separated (adam, sgd).
    #[arg(long, default_value = "adam", value_delimiter = ',')]
    optimizers: Vec<String>,
    /// Training-set sizes in trajectories, comma-separated (whole shards are used: the
    /// first shards holding at least this many); default: the whole set.
    #[arg(long, value_delimiter = ',')]
    train_trajectories: Vec<usize>,
    /// Epochs; default the thesis' (25 for the via-point net without obstacles, else 50).
    #[arg(long)]
    epochs: Option<usize>,
    /// Training seed of every cell.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Learning rate (for every optimiser).
    #[arg(long)]
    lr: Option<f64>,
    /// Evaluate on the first N test problems only.
    #[arg(long)]
    limit: Option<usize>,
    /// What each training's validation set holds out (`craneplan train --split`).
    #[arg(long, value_enum, default_value = "auto")]
    split: super::train::SplitArg,
}

/// One cell of the sweep.
#[derive(Clone, Debug)]
struct Cell {
    layers: usize,
    width: usize,
    optimizer: String,
    /// Requested training trajectories (`None`: all).
    trajectories: Option<usize>,
}

impl Cell {
    fn name(&self) -> String {
        let data = self.trajectories.map_or("all".to_string(), |n| n.to_string());
        format!("{}x{}-{}-{data}", self.layers, self.width, self.optimizer)
    }
}

pub fn sweep_command(ctx: &Globals, args: &SweepArgs) -> Result<ExitCode> {
    if args.layers.is_empty()
        || args.widths.is_empty()
        || args.layers.contains(&0)
        || args.widths.contains(&0)
    {
        bail!("--layers and --widths need positive numbers");
    }
    for o in &args.optimizers {
        if o != "adam" && o != "sgd" {
            bail!("--optimizers: {o:?} is not adam or sgd");
        }
    }
    if args.train_trajectories.contains(&0) {
        bail!("--train-trajectories must be positive");
    }
    let ds = DatasetDir::new(&args.data);
    if !ds.spec_path().is_file() {
        bail!(
            "--data {}: not a data set (no spec.json; make one with `craneplan generate`)",
            args.data.display()
        );
    }
    let spec = ds.spec().context("--data")?;
    if let Some(test) = &args.test {
        let t = DatasetDir::new(test).spec().with_context(|| format!("--test {}", test.display()))?;
        if t.scenario != spec.scenario || t.expert != spec.expert {
            bail!(
                "--test {} is a {} / {} set, the training data {} / {}",
                test.display(),
                t.scenario.name(),
                t.expert.name(),
                spec.scenario.name(),
                spec.expert.name()
            );
        }
    }
    let epochs = args
        .epochs
        .unwrap_or(if spec.scenario == ScenarioKind::None && spec.expert == Expert::Vpsto { 25 } else { 50 });
    let policy = spec.expert.policy().name();
    let out = &args.out;
    let cells_dir = out.join("cells");
    std::fs::create_dir_all(&cells_dir)
        .with_context(|| format!("--out: cannot create {}", cells_dir.display()))?;

    let sizes: Vec<Option<usize>> = if args.train_trajectories.is_empty() {
        vec![None]
    } else {
        args.train_trajectories.iter().map(|&n| Some(n)).collect()
    };
    let mut cells = Vec::new();
    for t in &sizes {
        for o in &args.optimizers {
            for &l in &args.layers {
                for &w in &args.widths {
                    cells.push(Cell { layers: l, width: w, optimizer: o.clone(), trajectories: *t });
                }
            }
        }
    }
    let mut results = Vec::new();
    for (i, cell) in cells.iter().enumerate() {
        let name = cell.name();
        eprintln!("sweep: cell {}/{} {name}", i + 1, cells.len());
        let (data_dir, used) = match cell.trajectories {
            Some(n) => subset(&args.data, &out.join(format!("data-{n}")), n)?,
            None => (args.data.clone(), None),
        };
        let model = cells_dir.join(format!("{name}.safetensors"));
        if !model.is_file() {
            let train = TrainArgs {
                data: data_dir,
                policy: Policy::from_str(policy, false).map_err(anyhow::Error::msg)?,
                layers: cell.layers,
                width: cell.width,
                epochs,
                out: model.clone(),
                seed: args.seed,
                lr: args.lr.unwrap_or(DEFAULT_LEARNING_RATE),
                optimizer: OptimizerArg::from_str(&cell.optimizer, false).map_err(anyhow::Error::msg)?,
                split: args.split,
                resume: true,
            };
            train_to_files(&train).with_context(|| format!("sweep cell {name}: training"))?;
        }
        let history = loss::read_csv(&cells_dir.join(format!("{name}.loss.csv")))?;
        let training = craneplan::learning::network::Network::load(&model)
            .with_context(|| format!("sweep cell {name}"))?
            .training;
        let report = match &args.test {
            Some(test) => Some(cell_report(ctx, args, test, &model, &cells_dir.join(&name))?),
            None => None,
        };
        results.push(CellResult { cell: cell.clone(), name, history, training, used, report });
    }

    // Loss curves of every cell in one figure (Figs. 4.4, 4.5, 4.9 …).
    let runs: Vec<(&str, &[EpochStats])> =
        results.iter().map(|r| (r.name.as_str(), r.history.as_slice())).collect();
    loss::draw_runs_png(
        &out.join("losses.png"),
        &runs,
        &format!("{} / {}: validation (thick) and training (thin) loss", spec.scenario.name(), policy),
    )?;
    let mut figures =
        vec![("losses.png".to_string(), "Training and validation loss of every cell".to_string())];
    if args.test.is_some() {
        figures.extend(cell_box_plots(out, &results, spec.expert, spec.scenario)?);
    }

    let md = sweep_markdown(args, &spec.summary(), epochs, policy, &results, &figures);
    write_atomic(&out.join("sweep.md"), md.as_bytes())?;
    let doc = json!({
        "data": args.data, "test": args.test, "policy": policy, "epochs": epochs, "seed": args.seed,
        "cells": results.iter().map(|r| {
            let (c, h, t) = (&r.cell, &r.history, &r.training);
            json!({
                "name": r.name, "layers": c.layers, "width": c.width, "optimizer": c.optimizer,
                "train_trajectories_requested": c.trajectories, "train_trajectories_used": r.used,
                "train_samples": t.train_samples, "val_samples": t.val_samples,
                "final_train_loss": h.last().map(|s| s.train_loss), "final_val_loss": h.last().map(|s| s.val_loss),
                "train_seconds": t.train_seconds, "summary": r.report.as_ref().map(|r| &r.summary),
            })
        }).collect::<Vec<_>>(),
    });
    write_atomic(&out.join("sweep.json"), serde_json::to_string_pretty(&doc)?.as_bytes())?;
    if ctx.json {
        return print_json(&doc);
    }
    println!("{} cells; wrote {}", results.len(), out.join("sweep.md").display());
    Ok(ExitCode::SUCCESS)
}

/// The evaluation of one cell's network in `dir`: read back from its `summary.json` if
/// the cell was evaluated, else evaluated as `craneplan eval --examples 3` does.
fn cell_report(ctx: &Globals, args: &SweepArgs, test: &Path, model: &Path, dir: &Path) -> Result<Report> {
    let summary = dir.join("summary.json");
    if summary.is_file() {
        let text =
            std::fs::read_to_string(&summary).with_context(|| format!("reading {}", summary.display()))?;
        return Report::from_json(&text).with_context(|| {
            format!(
                "{}: not a report of this craneplan; delete it to evaluate the cell again",
                summary.display()
            )
        });
    }
    let eval = EvalArgs {
        model: Some(model.to_path_buf()),
        test: test.to_path_buf(),
        report: dir.to_path_buf(),
        limit: args.limit,
        examples: 3,
        until_goal: None,
        rerun_expert: 0,
        expert_step_cap: None,
        threads: None,
        planner: None,
        rerun: None,
    };
    evaluate_to_files(ctx, &eval).with_context(|| format!("sweep cell {}: evaluation", dir.display()))
}

/// A data set of the first shards of `data` holding at least `n` trajectories, as
/// symbolic links in `dir`; returns the folder and the trajectories it holds.
fn subset(data: &Path, dir: &Path, n: usize) -> Result<(PathBuf, Option<usize>)> {
    let ds = DatasetDir::new(data);
    let spec = ds.spec()?;
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut total = 0;
    for i in 0..spec.num_shards() {
        if total >= n {
            break;
        }
        let src = ds.shard_path(i);
        if !src.is_file() {
            continue;
        }
        let meta = read_safetensors_metadata(&src)?;
        total += meta.get("succeeded").and_then(|v| v.parse::<usize>().ok()).unwrap_or(0);
        let link = dir.join(src.file_name().expect("shard file name"));
        if !link.exists() {
            let target = std::fs::canonicalize(&src)?;
            link_file(&target, &link)?;
        }
    }
    if total == 0 {
        bail!("--train-trajectories {n}: {} has no complete shard", data.display());
    }
    if total < n {
        eprintln!("sweep: {} holds only {total} trajectories; the {n} cell uses them all", data.display());
    }
    Ok((dir.to_path_buf(), Some(total)))
}

#[cfg(unix)]
fn link_file(target: &Path, link: &Path) -> Result<()> {
    std::os::unix::fs::symlink(target, link).with_context(|| format!("linking {}", link.display()))
}

#[cfg(not(unix))]
fn link_file(target: &Path, link: &Path) -> Result<()> {
    std::fs::copy(target, link).map(|_| ()).with_context(|| format!("copying to {}", link.display()))
}

/// One cell's training and, with a test set, its evaluation.
struct CellResult {
    cell: Cell,
    name: String,
    history: Vec<EpochStats>,
    training: TrainingInfo,
    /// Training trajectories in the shards used (a `--train-trajectories` cell).
    used: Option<usize>,
    report: Option<Report>,
}

/// One of the sweep tables: a cell's value as text.
type TableValue = Box<dyn Fn(&CellResult) -> String>;

/// A per-problem value for the box plots across cells (`None`: left out).
type Column = fn(&TrajectoryMetrics) -> Option<f64>;

fn cell_box_plots(
    out: &Path,
    results: &[CellResult],
    expert: Expert,
    scenario: ScenarioKind,
) -> Result<Vec<(String, String)>> {
    let mut figs = Vec::new();
    let mut plot =
        |file: &str, caption: &str, x: &str, column: Column, scale: f64, positive: bool| -> Result<()> {
            let groups: Vec<boxplot::Group> = results
                .iter()
                .map(|r| {
                    let problems = r.report.as_ref().map_or(&[][..], |r| r.problems.as_slice());
                    let values = problems
                        .iter()
                        .filter_map(column)
                        .filter(|v| v.is_finite() && (!positive || *v > 0.0))
                        .map(|v| v * scale)
                        .collect();
                    boxplot::Group::new(r.name.clone(), values)
                })
                .collect();
            boxplot::draw_png(&out.join(file), caption, x, &groups)?;
            figs.push((file.to_string(), caption.to_string()));
            Ok(())
        };
    if expert == Expert::Vpsto {
        plot(
            "duration.png",
            "Duration of collision-free net trajectories relative to VP-STO",
            "net / expert duration [%]",
            |m| if m.collision.collided { None } else { m.relative_duration },
            100.0,
            false,
        )?;
    } else {
        plot(
            "goal_error.png",
            "End-effector goal error",
            "gripper distance from the goal [cm]",
            |m| m.goal.map(|g| g.gripper),
            100.0,
            false,
        )?;
        plot(
            "velocity_violation.png",
            "Velocity limit violation (where exceeded)",
            "violation [% of the maximum]",
            |m| Some(m.limits.velocity),
            100.0,
            true,
        )?;
        plot(
            "energy.png",
            "Normalised remaining grapple energy",
            "energy",
            |m| m.goal.map(|g| g.energy),
            1.0,
            false,
        )?;
    }
    match scenario {
        ScenarioKind::Wall => plot(
            "wall_depth.png",
            "Collision depth in the wall",
            "depth [cm]",
            |m| Some(m.collision.wall_depth),
            100.0,
            true,
        )?,
        ScenarioKind::Trees => plot(
            "overlap_volume.png",
            "Collision volume",
            "overlap volume [m³]",
            |m| Some(m.collision.overlap_volume),
            1.0,
            true,
        )?,
        ScenarioKind::None => {}
    }
    Ok(figs)
}

/// The validation splits the cells' trainings used (one, unless cells came from runs
/// with different `--split`).
fn splits(results: &[CellResult]) -> String {
    let mut names: Vec<&str> = Vec::new();
    for r in results {
        if !names.contains(&r.training.split.as_str()) {
            names.push(&r.training.split);
        }
    }
    names.join(" / ")
}

fn sweep_markdown(
    args: &SweepArgs,
    data: &str,
    epochs: usize,
    policy: &str,
    results: &[CellResult],
    figures: &[(String, String)],
) -> String {
    let mut md = String::new();
    let w = &mut md;
    let _ = writeln!(w, "# Sweep: {policy} nets on {data}\n");
    let _ = writeln!(
        w,
        "{epochs} epochs, seed {}, batch 100, validation split by {}{}.\n",
        args.seed,
        splits(results),
        args.test.as_ref().map_or(String::new(), |t| format!(
            "; evaluated on `{}`{}",
            t.display(),
            args.limit.map_or(String::new(), |n| format!(" (first {n} problems)"))
        ))
    );
    let mut groups: Vec<(String, Option<usize>)> = Vec::new();
    for CellResult { cell: c, .. } in results {
        if !groups.contains(&(c.optimizer.clone(), c.trajectories)) {
            groups.push((c.optimizer.clone(), c.trajectories));
        }
    }
    for (opt, size) in &groups {
        let in_group: Vec<&CellResult> =
            results.iter().filter(|r| &r.cell.optimizer == opt && &r.cell.trajectories == size).collect();
        let used = in_group.first().and_then(|r| r.used);
        let _ = writeln!(
            w,
            "## {opt}, {}\n",
            size.map_or("all training data".to_string(), |n| format!(
                "≥ {n} training trajectories (whole shards: {})",
                used.unwrap_or(n)
            ))
        );
        let mut layers: Vec<usize> = in_group.iter().map(|r| r.cell.layers).collect();
        layers.dedup();
        layers.sort_unstable();
        layers.dedup();
        let mut widths: Vec<usize> = in_group.iter().map(|r| r.cell.width).collect();
        widths.sort_unstable();
        widths.dedup();
        let tables: Vec<(&str, TableValue)> = vec![
            (
                "collision rate",
                Box::new(|r: &CellResult| {
                    r.report
                        .as_ref()
                        .map_or("–".into(), |r| format!("{:.1} %", 100.0 * r.summary.collision_rate))
                }),
            ),
            (
                "final validation loss",
                Box::new(|r: &CellResult| {
                    r.history.last().map_or("–".into(), |s| format!("{:.3e}", s.val_loss))
                }),
            ),
            ("training time", Box::new(|r: &CellResult| format!("{:.0} s", r.training.train_seconds))),
        ];
        for (title, value) in &tables {
            if *title == "collision rate" && args.test.is_none() {
                continue;
            }
            let _ = writeln!(w, "**{title}**\n");
            let _ = writeln!(
                w,
                "| | {} |",
                layers
                    .iter()
                    .map(|l| format!("{l} layer{}", if *l == 1 { "" } else { "s" }))
                    .collect::<Vec<_>>()
                    .join(" | ")
            );
            let _ = writeln!(w, "|---|{}", "---|".repeat(layers.len()));
            for wd in &widths {
                let cells: Vec<String> = layers
                    .iter()
                    .map(|l| {
                        in_group
                            .iter()
                            .find(|r| r.cell.layers == *l && r.cell.width == *wd)
                            .map_or("".into(), |r| value(r))
                    })
                    .collect();
                let _ = writeln!(w, "| {wd} neurons | {} |", cells.join(" | "));
            }
            let _ = writeln!(w);
        }
    }
    let _ = writeln!(w, "## Figures\n");
    for (file, caption) in figures {
        let _ = writeln!(w, "**{caption}**\n\n![{caption}]({file})\n");
    }
    md
}
