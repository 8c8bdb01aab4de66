//! `craneplan render`: the workbench's 3D view of a scenario (crane at the start, ghost
//! crane at the goal, the planned gripper path) drawn offscreen and written as a PNG.

use super::Globals;
use super::output::write_atomic;
use super::plan::{ProblemArgs, optional_problem};
use super::print_json;
use anyhow::{Context, Result, bail};
use craneplan::kinematics::hanging_configuration;
use craneplan::planning::Planner;
use craneplan_app::render::offscreen::{Offscreen, encode_png};
use craneplan_app::render::scene::{self, PATH_COLORS, gripper_path};
use craneplan_app::render::{Camera, Path, SceneSpec, ViewPreset};
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct RenderArgs {
    #[command(flatten)]
    problem: ProblemArgs,
    /// Plan with this planner and draw the gripper path.
    #[arg(long, value_parser = super::args::planner_parser())]
    planner: Option<Planner>,
    /// Draw a trajectory file planned elsewhere (`craneplan plan --out`, an export): its
    /// scenario, goal and gripper path; the scenario and goal options are not used.
    #[arg(long, value_name = "FILE", conflicts_with = "planner")]
    trajectory: Option<PathBuf>,
    /// Random seed of the planner.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Viewpoint.
    #[arg(long, value_enum, default_value = "iso")]
    view: ViewPreset,
    /// Image size WIDTHxHEIGHT in pixels.
    #[arg(long, default_value = "1280x720")]
    size: String,
    /// Overlay the collision bodies of crane and obstacles.
    #[arg(long)]
    collision: bool,
    /// Render this many frames and report the mean time per frame (for measurements).
    #[arg(long, default_value_t = 1, hide = true)]
    frames: u32,
    /// Output PNG (replaced atomically).
    #[arg(long)]
    out: PathBuf,
}

/// `WIDTHxHEIGHT`, each 16–8192 pixels.
pub fn parse_size(text: &str) -> Result<[u32; 2]> {
    let parts: Vec<&str> = text.split(['x', 'X', '×']).collect();
    let [w, h] = parts.as_slice() else {
        bail!("--size: expected WIDTHxHEIGHT (e.g. 1280x720), got '{text}'")
    };
    let parse = |s: &str| -> Result<u32> {
        let v: u32 = s.trim().parse().with_context(|| format!("--size: '{s}' is not a whole number"))?;
        if !(16..=8192).contains(&v) {
            bail!("--size: {v} pixels is outside 16–8192");
        }
        Ok(v)
    };
    Ok([parse(w)?, parse(h)?])
}

pub fn render(g: &Globals, a: &RenderArgs) -> Result<ExitCode> {
    let [width, height] = parse_size(&a.size)?;
    if a.frames == 0 {
        bail!("--frames: at least 1");
    }
    let m = &g.model;
    let file = a.trajectory.as_deref().map(|f| super::plan::load_trajectory(g, f)).transpose()?;
    let (scenario, problem) = match &file {
        Some(f) => (f.scenario.clone(), Some(f.problem())),
        None => optional_problem(g, &a.problem)?,
    };
    if a.planner.is_some() && problem.is_none() {
        bail!("--planner needs a goal: give --goal q1,q2,q3,q4,q7 or --goal-xyz X,Y,Z");
    }
    let start_qa = problem.as_ref().map_or_else(|| scenario.start_qa_or_default(m), |p| p.start_qa);
    let start_q = hanging_configuration(m, &start_qa);
    let mut paths = Vec::new();
    let mut plan_summary = None;
    let outcome = match (a.planner, &problem, &file) {
        (_, _, Some(f)) => Some(f.outcome()),
        (Some(kind), Some(p), None) => Some(super::planners::run(g, kind, p, a.seed, None)?),
        _ => None,
    };
    if let Some(outcome) = outcome {
        let kind = outcome.planner;
        let color = PATH_COLORS[kind as usize];
        paths.push(Path { points: gripper_path(m, &outcome.trajectory.q), color });
        plan_summary = Some(json!({
            "planner": kind.name(), "duration": outcome.trajectory.duration(),
            "compute_time_s": outcome.compute_time_s, "stop_reason": outcome.stop.kind.key(),
        }));
    }
    let spec = SceneSpec {
        obstacles: scenario.obstacles.clone(),
        q: start_q,
        show_crane: true,
        cranes: Vec::new(),
        ghost_q: problem.as_ref().map(|p| hanging_configuration(m, &p.goal_qa)),
        goal: problem.as_ref().map(|p| (p.goal_gripper, true)),
        paths,
        show_collision: a.collision,
        show_handles: false,
        invalid_trees: Vec::new(),
    };
    let mesh = scene::build(m, &spec);
    let mut gpu = Offscreen::new()?;
    let camera = Camera::preset(a.view);
    let mut frame = gpu.render(&mesh, &camera, width, height)?;
    let first = frame.render_time;
    let mut total = std::time::Duration::ZERO;
    for _ in 1..a.frames {
        frame = gpu.render(&mesh, &camera, width, height)?;
        total += frame.render_time;
    }
    let mean = if a.frames > 1 { total / (a.frames - 1) } else { first };
    let png = encode_png(&frame).context("encoding the PNG")?;
    write_atomic(&a.out, &png)?;
    let triangles = mesh.triangle_count();
    if g.json {
        return print_json(&json!({
            "out": a.out.display().to_string(), "width": width, "height": height,
            "triangles": triangles, "adapter": gpu.adapter,
            "first_frame_s": first.as_secs_f64(), "mean_frame_s": mean.as_secs_f64(), "frames": a.frames,
            "plan": plan_summary,
        }));
    }
    println!(
        "wrote {} ({width}x{height}, {triangles} triangles, frame {:.0} ms{} on {})",
        a.out.display(),
        first.as_secs_f64() * 1e3,
        if a.frames > 1 {
            format!(", mean of {} more {:.0} ms", a.frames - 1, mean.as_secs_f64() * 1e3)
        } else {
            String::new()
        },
        gpu.adapter
    );
    Ok(ExitCode::SUCCESS)
}
