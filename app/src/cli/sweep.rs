//! `craneplan sweep`: the studies of thesis §4.2 over many trainings — net size (layers ×
//! width, Tables 4.4–4.8), optimiser (Adam vs SGD, Fig. 4.4) and amount of training data
//! (Fig. 4.9). Every cell is one `craneplan train` and, with `--test`, one
//! `craneplan eval`, run as child processes of this binary so that a cell is exactly what
//! the two documented commands give; a finished cell (its model, its `summary.json`) is
//! skipped, and an interrupted training resumes from its checkpoint, so re-running the
//! same command continues a sweep. The result is `sweep.md` (tables in the thesis'
//! layout), `sweep.json`, the loss curves of every cell in one figure and, with a test
//! set, box plots across the cells.

use super::output::write_atomic;
use super::{Globals, print_json};
use crate::plots::{boxplot, loss};
use anyhow::{Context, Result, bail};
use clap::ValueEnum as _;
use craneplan::generate::read_safetensors_metadata;
use craneplan::learning::dataset::{DatasetDir, Expert, ScenarioKind};
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};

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
            let mut a: Vec<String> = vec![
                "train".into(),
                "--data".into(),
                data_dir.display().to_string(),
                "--policy".into(),
                policy.into(),
                "--layers".into(),
                cell.layers.to_string(),
                "--width".into(),
                cell.width.to_string(),
                "--epochs".into(),
                epochs.to_string(),
                "--seed".into(),
                args.seed.to_string(),
                "--optimizer".into(),
                cell.optimizer.clone(),
                "--out".into(),
                model.display().to_string(),
                "--resume".into(),
            ];
            if let Some(lr) = args.lr {
                a.extend(["--lr".into(), lr.to_string()]);
            }
            let split = args.split.to_possible_value().expect("not skipped").get_name().to_string();
            a.extend(["--split".into(), split]);
            child(ctx, &a, &cells_dir.join(format!("{name}.train.log")))?;
        }
        let history = loss::read_csv(&cells_dir.join(format!("{name}.loss.csv")))?;
        let net_info = craneplan::learning::network::Network::load(&model)
            .with_context(|| format!("sweep cell {name}"))?
            .training;
        let mut summary = Value::Null;
        if let Some(test) = &args.test {
            let report = cells_dir.join(&name);
            let summary_path = report.join("summary.json");
            if !summary_path.is_file() {
                let mut a: Vec<String> = vec![
                    "eval".into(),
                    "--model".into(),
                    model.display().to_string(),
                    "--test".into(),
                    test.display().to_string(),
                    "--report".into(),
                    report.display().to_string(),
                    "--examples".into(),
                    "3".into(),
                ];
                if let Some(n) = args.limit {
                    a.extend(["--limit".into(), n.to_string()]);
                }
                child(ctx, &a, &cells_dir.join(format!("{name}.eval.log")))?;
            }
            let text = std::fs::read_to_string(&summary_path)
                .with_context(|| format!("reading {}", summary_path.display()))?;
            summary = serde_json::from_str::<Value>(&text)?["summary"].clone();
        }
        results.push((cell.clone(), name, history, net_info, used, summary));
    }

    // Loss curves of every cell in one figure (Figs. 4.4, 4.5, 4.9 …).
    let runs: Vec<(&str, &[craneplan::learning::EpochStats])> =
        results.iter().map(|(_, n, h, ..)| (n.as_str(), h.as_slice())).collect();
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
        "cells": results.iter().map(|(c, n, h, t, used, s)| json!({
            "name": n, "layers": c.layers, "width": c.width, "optimizer": c.optimizer,
            "train_trajectories_requested": c.trajectories, "train_trajectories_used": used,
            "train_samples": t.train_samples, "val_samples": t.val_samples,
            "final_train_loss": h.last().map(|s| s.train_loss), "final_val_loss": h.last().map(|s| s.val_loss),
            "train_seconds": t.train_seconds, "summary": s,
        })).collect::<Vec<_>>(),
    });
    write_atomic(&out.join("sweep.json"), serde_json::to_string_pretty(&doc)?.as_bytes())?;
    if ctx.json {
        return print_json(&doc);
    }
    println!("{} cells; wrote {}", results.len(), out.join("sweep.md").display());
    Ok(ExitCode::SUCCESS)
}

/// Run this binary with `args` (and the global `--crane`), its stdout into `log`.
fn child(ctx: &Globals, args: &[String], log: &Path) -> Result<()> {
    let exe = std::env::current_exe().context("locating the craneplan binary")?;
    let mut cmd = Command::new(exe);
    if let Some(c) = &ctx.crane {
        cmd.arg("--crane").arg(c);
    }
    let file = std::fs::File::create(log).with_context(|| format!("creating {}", log.display()))?;
    let status = cmd.args(args).stdout(Stdio::from(file)).stderr(Stdio::inherit()).status()?;
    if !status.success() {
        bail!("`craneplan {}` failed ({status}); see the message above", args.join(" "));
    }
    Ok(())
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

type CellResult = (
    Cell,
    String,
    Vec<craneplan::learning::EpochStats>,
    craneplan::learning::TrainingInfo,
    Option<usize>,
    Value,
);

/// Which CSV rows count: the row's fields and a lookup of a column by name.
type Keep = fn(&[&str], &dyn Fn(&str) -> usize) -> bool;

/// One of the sweep tables: a cell's value as text.
type TableValue = Box<dyn Fn(&CellResult) -> String>;

/// Column `name` of a cell's `metrics.csv` as numbers, rows filtered by `keep`.
fn csv_column(path: &Path, name: &str, keep: Keep) -> Result<Vec<f64>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let idx = |n: &str| header.iter().position(|h| *h == n).unwrap_or(usize::MAX);
    let c = idx(name);
    Ok(lines
        .map(|l| l.split(',').collect::<Vec<&str>>())
        .filter(|f| keep(f, &idx))
        .filter_map(|f| f.get(c).and_then(|v| v.parse::<f64>().ok()))
        .collect())
}

fn cell_box_plots(
    out: &Path,
    results: &[CellResult],
    expert: Expert,
    scenario: ScenarioKind,
) -> Result<Vec<(String, String)>> {
    let metrics = |name: &str| out.join("cells").join(name).join("metrics.csv");
    let all: Keep = |_, _| true;
    let free: Keep = |f, idx| f.get(idx("collided")) == Some(&"false");
    let mut figs = Vec::new();
    let mut plot = |file: &str,
                    caption: &str,
                    x: &str,
                    column: &str,
                    scale: f64,
                    keep: Keep,
                    positive: bool|
     -> Result<()> {
        let groups: Vec<boxplot::Group> = results
            .iter()
            .map(|(_, n, ..)| {
                let v = csv_column(&metrics(n), column, keep)?;
                Ok(boxplot::Group::new(
                    n.clone(),
                    v.into_iter().filter(|&x| !positive || x > 0.0).map(|x| x * scale).collect(),
                ))
            })
            .collect::<Result<_>>()?;
        boxplot::draw_png(&out.join(file), caption, x, &groups)?;
        figs.push((file.to_string(), caption.to_string()));
        Ok(())
    };
    if expert == Expert::Vpsto {
        plot(
            "duration.png",
            "Duration of collision-free net trajectories relative to VP-STO",
            "net / expert duration [%]",
            "relative_duration",
            100.0,
            free,
            false,
        )?;
    } else {
        plot(
            "goal_error.png",
            "End-effector goal error",
            "gripper distance from the goal [cm]",
            "gripper_error_m",
            100.0,
            all,
            false,
        )?;
        plot(
            "velocity_violation.png",
            "Velocity limit violation (where exceeded)",
            "violation [% of the maximum]",
            "velocity_violation",
            100.0,
            all,
            true,
        )?;
        plot("energy.png", "Normalised remaining grapple energy", "energy", "energy", 1.0, all, false)?;
    }
    match scenario {
        ScenarioKind::Wall => plot(
            "wall_depth.png",
            "Collision depth in the wall",
            "depth [cm]",
            "wall_depth_m",
            100.0,
            all,
            true,
        )?,
        ScenarioKind::Trees => plot(
            "overlap_volume.png",
            "Collision volume",
            "overlap volume [m³]",
            "overlap_m3",
            1.0,
            all,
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
    for (_, _, _, info, ..) in results {
        if !names.contains(&info.split.as_str()) {
            names.push(&info.split);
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
    for (c, ..) in results {
        if !groups.contains(&(c.optimizer.clone(), c.trajectories)) {
            groups.push((c.optimizer.clone(), c.trajectories));
        }
    }
    for (opt, size) in &groups {
        let in_group: Vec<&CellResult> =
            results.iter().filter(|(c, ..)| &c.optimizer == opt && &c.trajectories == size).collect();
        let used = in_group.first().and_then(|r| r.4);
        let _ = writeln!(
            w,
            "## {opt}, {}\n",
            size.map_or("all training data".to_string(), |n| format!(
                "≥ {n} training trajectories (whole shards: {})",
                used.unwrap_or(n)
            ))
        );
        let mut layers: Vec<usize> = in_group.iter().map(|r| r.0.layers).collect();
        layers.dedup();
        layers.sort_unstable();
        layers.dedup();
        let mut widths: Vec<usize> = in_group.iter().map(|r| r.0.width).collect();
        widths.sort_unstable();
        widths.dedup();
        let tables: Vec<(&str, TableValue)> = vec![
            (
                "collision rate",
                Box::new(|r: &CellResult| {
                    r.5["collision_rate"].as_f64().map_or("–".into(), |v| format!("{:.1} %", 100.0 * v))
                }),
            ),
            (
                "final validation loss",
                Box::new(|r: &CellResult| r.2.last().map_or("–".into(), |s| format!("{:.3e}", s.val_loss))),
            ),
            ("training time", Box::new(|r: &CellResult| format!("{:.0} s", r.3.train_seconds))),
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
                            .find(|r| r.0.layers == *l && r.0.width == *wd)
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
