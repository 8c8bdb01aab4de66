//! `craneplan publish`: plan one problem with the chosen planners and publish the scene,
//! the trajectories and the playing crane states on zenoh (keys and payloads in
//! [`craneplan_app::publish`] and docs/ZENOH_FORMAT.md).

use super::plan::{ProblemArgs, problem};
use super::{Globals, print_json};
use anyhow::{Result, bail};
use craneplan::planners::{RunControl, Trajectory};
use craneplan::planning::{NetworkChoice, Planner, PlannerSettings, plan};
use craneplan_app::publish::{
    DEFAULT_ENDPOINT, Publisher, Role, SETTLE, StateEncoder, check_endpoint, scene_payload,
    trajectory_payload,
};
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

#[derive(Debug, clap::Args)]
pub struct PublishArgs {
    #[command(flatten)]
    problem: ProblemArgs,
    /// Planners whose trajectories are published, comma-separated (networks use the
    /// shipped nets; one missing for the scenario is skipped with a note).
    #[arg(long, value_parser = super::args::planner_parser(), value_delimiter = ',', default_value = "vpsto-net")]
    planners: Vec<Planner>,
    /// Publish a trajectory file planned elsewhere instead of planning (once per file;
    /// the first file's scenario and goal are published; one run per planner).
    #[arg(long, value_name = "FILE")]
    trajectory: Vec<PathBuf>,
    /// Random seed of the experts.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// zenoh endpoint (tcp/HOST:PORT); loopback by default.
    #[arg(long, default_value = DEFAULT_ENDPOINT)]
    endpoint: String,
    /// Listen on the endpoint instead of connecting to it (by default the long-running
    /// bridge listens and the publisher connects).
    #[arg(long)]
    listen: bool,
    /// Seconds to wait for a subscriber before giving up (messages sent earlier are lost).
    #[arg(long, default_value_t = 10.0)]
    wait: f64,
    /// Play the trajectories this many times (states on craneplan/state/<planner>).
    #[arg(long, default_value_t = 1)]
    loops: u32,
    /// State messages per second and planner; default: the trajectory's own rate (1/dt).
    #[arg(long)]
    rate: Option<f64>,
    /// Send exactly this many state messages per planner (cycling through the
    /// trajectory) instead of --loops; for latency measurements.
    #[arg(long)]
    count: Option<u64>,
}

pub fn publish_cmd(g: &Globals, a: &PublishArgs) -> Result<ExitCode> {
    let m = &g.model;
    check_endpoint(&a.endpoint)?;
    if !(a.wait.is_finite() && (0.0..=3600.0).contains(&a.wait)) {
        bail!("--wait: give a number of seconds in [0, 3600], got {}", a.wait);
    }
    if let Some(r) = a.rate
        && !(r.is_finite() && r > 0.0 && r <= 10_000.0)
    {
        bail!("--rate: give messages per second in (0, 10000], got {r}");
    }
    let mut runs: Vec<(Planner, Trajectory)> = Vec::new();
    let mut skipped = Vec::new();
    let files =
        a.trajectory.iter().map(|f| super::plan::load_trajectory(g, f)).collect::<Result<Vec<_>>>()?;
    let p = match files.first() {
        Some(f) => f.problem(),
        None => problem(g, &a.problem)?,
    };
    for f in &files {
        if runs.iter().any(|(k, _)| *k == f.planner) {
            skipped
                .push(json!({ "planner": f.planner.name(), "reason": "a second file of the same planner" }));
        } else {
            runs.push((f.planner, f.trajectory()));
        }
    }
    let planners: &[Planner] = if files.is_empty() { &a.planners } else { &[] };
    for &kind in planners {
        if runs.iter().any(|(k, _)| *k == kind) {
            continue;
        }
        match plan(
            m,
            kind,
            &p,
            &PlannerSettings::seeded(a.seed),
            NetworkChoice::Shipped,
            &RunControl::default(),
        ) {
            Ok(o) if !o.trajectory.is_empty() => runs.push((kind, o.trajectory)),
            Ok(_) => skipped.push(json!({ "planner": kind.name(), "reason": "empty trajectory" })),
            Err(e) if kind.policy().is_some() => {
                skipped.push(json!({ "planner": kind.name(), "reason": format!("{e:#}") }))
            }
            Err(e) => return Err(anyhow::Error::new(e).context(format!("planner {}", kind.name()))),
        }
    }
    if runs.is_empty() {
        bail!("nothing to publish: every planner was skipped ({})", serde_json::Value::from(skipped));
    }

    let role = if a.listen { Role::Listen } else { Role::Connect };
    let mut publisher = Publisher::open(&a.endpoint, role)?;
    // A counted run: every state reaches the bridge (waiting on a full queue rather than
    // dropping), so counts and latencies are over all of them.
    publisher.block_states();
    for (kind, _) in &runs {
        publisher.declare_planner(kind.name())?;
    }
    if !publisher.wait_for_subscriber(Duration::from_secs_f64(a.wait)) {
        bail!(
            "no subscriber on craneplan/scene within {} s: start the bridge first \
             (app/bridges/viser_bridge.py --endpoint {})",
            a.wait,
            a.endpoint
        );
    }
    std::thread::sleep(SETTLE);
    let scene = scene_payload(m, &p.scenario);
    let trajectories: Vec<_> =
        runs.iter().map(|(k, t)| trajectory_payload(m, k.name(), t, Some(&p.goal_qa))).collect();
    let send_static = |publisher: &mut Publisher| -> Result<()> {
        publisher.put_scene(&scene)?;
        for ((k, _), doc) in runs.iter().zip(&trajectories) {
            publisher.put_trajectory(k.name(), doc)?;
        }
        Ok(())
    };
    send_static(&mut publisher)?;

    let dt = runs[0].1.dt;
    let rate = a.rate.unwrap_or(1.0 / dt);
    let longest = runs.iter().map(|(_, t)| t.len()).max().unwrap_or(1);
    let steps = match a.count {
        Some(n) => n,
        None => longest as u64 * u64::from(a.loops),
    };
    let mut encoder = StateEncoder::new(m);
    let start = Instant::now();
    for seq in 0..steps {
        let k = (seq % longest as u64) as usize;
        if k == 0 && seq > 0 {
            // A new loop: repeat scene and paths for viewers that joined late.
            send_static(&mut publisher)?;
        }
        let due = start + Duration::from_secs_f64(seq as f64 / rate);
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        for (kind, traj) in &runs {
            let i = k.min(traj.len() - 1);
            let doc = encoder.payload(m, kind.name(), seq, i as f64 * traj.dt, &traj.q[i]);
            publisher.put_state(kind.name(), &doc)?;
        }
    }
    // Let the last messages leave before the session closes.
    std::thread::sleep(Duration::from_millis(300));
    let elapsed = start.elapsed().as_secs_f64();
    let doc = json!({
        "endpoint": a.endpoint,
        "planners": runs.iter().map(|(k, _)| k.name()).collect::<Vec<_>>(),
        "skipped": skipped,
        "states_per_planner": steps,
        "rate": rate,
        "elapsed_s": elapsed,
    });
    if g.json {
        return print_json(&doc);
    }
    for s in &skipped {
        println!("skipped {}: {}", s["planner"].as_str().unwrap_or("?"), s["reason"].as_str().unwrap_or("?"));
    }
    println!(
        "published the scene, {} trajectories and {} states per planner on {} in {:.1} s",
        runs.len(),
        steps,
        a.endpoint,
        elapsed
    );
    Ok(ExitCode::SUCCESS)
}
