//! `craneplan generate`: expert trajectories for sampled goals, as a sharded, resumable
//! `safetensors` data set (layout in `craneplan::learning::dataset`; batch recipes in
//! docs/DATA_GENERATION.md).

use super::{Globals, print_json};
use anyhow::{Context, Result, bail};
use craneplan::generate::{Progress, ShardAssignment, generate};
use craneplan::learning::dataset::{DatasetSpec, Expert, ScenarioKind};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

#[derive(Debug, clap::Args)]
pub struct GenerateArgs {
    /// Obstacle family: none, wall (the six training heights in turn), trees (random layouts).
    #[arg(long)]
    scenario: String,
    /// Expert: vpsto (data for the via-point net) or ilqr (data for the control net).
    #[arg(long)]
    expert: String,
    /// Problems (expert runs); failed runs are counted and left out.
    #[arg(long)]
    count: usize,
    /// Data-set seed: goals, tree layouts and the expert's randomness follow from it.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output directory (created; a restart into it resumes).
    #[arg(long)]
    out: PathBuf,
    /// Problems per shard (the unit of resumption).
    #[arg(long, default_value_t = 250)]
    shard_size: usize,
    /// Trees: goals per tree layout.
    #[arg(long, default_value_t = 1000)]
    per_layout: usize,
    /// Generate only shards i with i mod N = I (I/N), for job arrays.
    #[arg(long, default_value = "0/1")]
    shard: String,
    /// The expert's clearance, m, recorded in the data set. VP-STO: to every obstacle, in
    /// its cost (default 0.01). iLQR: to the truck's boxes, as a constraint margin
    /// (default 0.04; the other obstacles keep 0.04, since goals lie 5 cm from them). A
    /// larger one keeps the expert's paths farther from the stake walls beside the start,
    /// so that a network imitating them has room for its error.
    #[arg(long)]
    clearance: Option<f64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
}

pub fn generate_cmd(ctx: &Globals, args: &GenerateArgs) -> Result<ExitCode> {
    let scenario = ScenarioKind::from_name(&args.scenario)
        .with_context(|| format!("--scenario must be none, wall or trees, got {:?}", args.scenario))?;
    let expert = Expert::from_name(&args.expert)
        .with_context(|| format!("--expert must be vpsto or ilqr, got {:?}", args.expert))?;
    let assignment = ShardAssignment::parse(&args.shard).map_err(anyhow::Error::msg)?;
    if args.count == 0 {
        bail!("--count must be at least 1");
    }
    let mut spec = DatasetSpec::new(scenario, expert, args.count, args.seed);
    spec.shard_size = args.shard_size;
    spec.per_layout = args.per_layout;
    if let Some(c) = args.clearance {
        if !c.is_finite() {
            bail!("--clearance must be a number of metres, got {c}");
        }
        spec.set_clearance(c);
    }
    if let Some(n) = args.threads {
        // Only the first call configures the global pool; a CLI run makes exactly one.
        rayon::ThreadPoolBuilder::new().num_threads(n.max(1)).build_global().ok();
    }
    // Drawn on stderr when it is a terminal (indicatif hides it otherwise), never with --json.
    // Without a terminal (a batch job's log) one line per written shard says the same.
    let bar = if ctx.json { ProgressBar::hidden() } else { ProgressBar::new(0) };
    let log_lines = !ctx.json && !std::io::stderr().is_terminal();
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} trajectories  {per_sec}  ETA {eta}  {msg}")
            .expect("valid template"),
    );
    let on_progress = |p: Progress| match p {
        Progress::Start { todo, already_done } => {
            bar.set_length(todo as u64);
            if already_done > 0 {
                bar.println(format!("resuming: {already_done} problems already in complete shards"));
            }
        }
        Progress::Problem => bar.inc(1),
        Progress::Shard { index } => {
            bar.set_message(format!("shard {index} written"));
            if log_lines {
                eprintln!("{}", shard_line(index, bar.position(), bar.length().unwrap_or(0), bar.elapsed()));
            }
        }
    };
    let report = generate(&ctx.model, &args.out, &spec, assignment, &on_progress)
        .with_context(|| format!("generating into {}", args.out.display()))?;
    bar.finish_and_clear();
    if ctx.json {
        return print_json(&serde_json::to_value(&report)?);
    }
    for r in &report.replaced {
        eprintln!("warning: regenerated a shard that did not check out: {r}");
    }
    println!(
        "{}: {} shard(s) generated, {} already complete; {} trajectories ok, {} failed (left out), {} rows, {:.1} s",
        args.out.display(),
        report.generated,
        report.skipped,
        report.succeeded,
        report.failed,
        report.rows,
        report.seconds
    );
    Ok(ExitCode::SUCCESS)
}

/// The log line of a written shard: problems done of this run's total, rate, ETA.
fn shard_line(index: usize, done: u64, total: u64, elapsed: Duration) -> String {
    let secs = elapsed.as_secs_f64();
    let rate = if secs > 0.0 { done as f64 / secs } else { 0.0 };
    let eta =
        if rate > 0.0 { format!("{:.0} s", total.saturating_sub(done) as f64 / rate) } else { "-".into() };
    format!("shard {index} written: {done}/{total} problems, {rate:.1} problems/s, ETA {eta}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_line_rate_and_eta() {
        let l = shard_line(3, 100, 400, Duration::from_secs(20));
        assert_eq!(l, "shard 3 written: 100/400 problems, 5.0 problems/s, ETA 60 s");
        assert!(shard_line(0, 0, 10, Duration::ZERO).ends_with("ETA -"));
    }
}
