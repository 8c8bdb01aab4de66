//! Rerun recordings (`.rrd`) of planning runs, for reviews in the Rerun viewer.
//!
//! One recording holds one scenario and any number of runs (planner trajectories):
//!
//! * `world/scene/<kind>/<name>` — the static scene (truck boxes, wall, trees, ground);
//! * `world/<run>/crane/column/main_boom/…` — the crane as a transform hierarchy that
//!   mirrors the kinematic chain: one entity per moving body with its joint transform on
//!   the `time` timeline, its collision shapes (`shape_<name>`) and a stick to its child
//!   joints (`link`); `world/<run>/gripper_path` (line strip) and `world/<run>/goal`;
//! * `plots/<run>/q/q1…q7`, `qd/qd1…qd7`, `u/u1…u7` (when the planner outputs controls),
//!   `clearance` (m, smallest signed distance to any obstacle) and `grapple_energy`
//!   (normalised, 0 = at rest) — scalars on the `time` timeline, seconds from the start;
//! * `info/scenario`, `info/<run>/settings`, `info/<run>/validation` — text documents.
//!
//! A blueprint opens the 3D view and the joint plots side by side. Rows are sent as
//! columns (one chunk per entity and trajectory), which keeps writing fast.

pub mod geometry;

use anyhow::{Context, Result};
use craneplan::Model;
use craneplan::collision::CollisionChecker;
use craneplan::dynamics::grapple_energy;
use craneplan::kinematics::{forward_kinematics, gripper_position, hanging_configuration};
use craneplan::model::{ActuatedVector, Data, Q_NAMES, QD_NAMES, U_NAMES};
use craneplan::planners::Trajectory;
use craneplan::planners::validation::Validation;
use craneplan::planning::{PlanOutcome, Problem};
use craneplan::scene::Scenario;
use geometry::{ShapePose, body_paths, child_joint_origins, crane_shapes, scene_shapes};
use nalgebra::{UnitQuaternion, Vector3};
/// The Rerun SDK under the name its documentation uses: what the `rerun` crate re-exports
/// with its `sdk` feature (see the workspace Cargo.toml for why not `rerun` itself).
mod rerun {
    pub use re_sdk::log::TimeColumn;
    pub use re_sdk::*;
    pub use re_sdk_types::archetypes::*;
    pub use re_sdk_types::components::{Color, FillMode};
    pub use re_sdk_types::datatypes::Quaternion;
}

use rerun::blueprint::{
    Blueprint, BlueprintActivation, ContainerLike, Horizontal, Spatial3DView, Tabs, TimeSeriesView, Vertical,
};
use rerun::{RecordingStream, TimeColumn};
use std::path::Path;

/// Application id of the recordings (the viewer groups recordings by it).
pub const APP_ID: &str = "craneplan";
/// Name of the timeline every trajectory is on (seconds from its start).
pub const TIMELINE: &str = "time";

/// One planner run to record.
#[derive(Clone, Debug)]
pub struct Run<'a> {
    /// Entity name of the run (`vpsto`, `oc-net`, `vpsto-g03`, …): letters, digits, `-`, `_`.
    pub name: &'a str,
    pub trajectory: &'a Trajectory,
    /// Goal, actuated joints [q1 q2 q3 q4 q7] (grapple hanging); drawn as a marker.
    pub goal_qa: Option<&'a ActuatedVector>,
    /// Dense validation of the trajectory, shown as text.
    pub validation: Option<&'a Validation>,
    /// Planner settings and run facts as pretty JSON (for a planner's outcome: the
    /// trajectory file's `settings`), shown as text.
    pub settings: Option<String>,
}

impl<'a> Run<'a> {
    /// A planner's outcome for `problem` with its dense validation, as one run.
    pub fn of(
        name: &'a str,
        problem: &'a Problem,
        outcome: &'a PlanOutcome,
        validation: &'a Validation,
    ) -> Self {
        Run {
            name,
            trajectory: &outcome.trajectory,
            goal_qa: Some(&problem.goal_qa),
            validation: Some(validation),
            settings: serde_json::to_string_pretty(&outcome.details).ok(),
        }
    }
}

/// One recording of a file: a scenario and the runs in it.
#[derive(Clone, Debug)]
pub struct Recording<'a> {
    /// Shown in the viewer's recording list (`test problem 12`); `None`: the app id.
    pub name: Option<String>,
    pub scenario: &'a Scenario,
    pub runs: Vec<Run<'a>>,
}

/// What a file holds.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Summary {
    pub recordings: usize,
    pub runs: usize,
    /// Samples over all runs (time points of the crane transforms).
    pub time_points: usize,
}

/// Write `runs` in `scenario` as one recording to a new `.rrd` file at `path` (see
/// [`save_all`]).
pub fn save(model: &Model, scenario: &Scenario, runs: &[Run], path: &Path) -> Result<Summary> {
    save_all(model, &[Recording { name: None, scenario, runs: runs.to_vec() }], path)
}

/// Write several recordings (each with its own scene, e.g. the test problems of an
/// evaluation) into one `.rrd` file at `path`, with one blueprint for all of them (the
/// viewer lists the recordings; the layout is the same in each). Written atomically
/// ([`craneplan::io::write_atomic`]): an existing file is only replaced by a whole new one.
pub fn save_all(model: &Model, recordings: &[Recording], path: &Path) -> Result<Summary> {
    anyhow::ensure!(!recordings.is_empty(), "nothing to record");
    for r in recordings {
        check_names(&r.runs)?;
    }
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    anyhow::ensure!(
        dir.is_dir(),
        "cannot write the recording {}: folder {} does not exist",
        path.display(),
        dir.display()
    );
    let (bytes, summary) = encode(model, recordings)?;
    craneplan::io::write_atomic(path, &bytes)
        .with_context(|| format!("cannot write the recording {}", path.display()))?;
    Ok(summary)
}

/// The recordings as the bytes of an `.rrd` file (in memory: a few MB for a review).
pub fn encode(model: &Model, recordings: &[Recording]) -> Result<(Vec<u8>, Summary)> {
    let mut summary = Summary { recordings: recordings.len(), runs: 0, time_points: 0 };
    let mut streams = Vec::with_capacity(recordings.len());
    for (i, r) in recordings.iter().enumerate() {
        let mut builder = rerun::RecordingStreamBuilder::new(APP_ID);
        if let Some(name) = &r.name {
            builder = builder.recording_name(name.clone());
        }
        let (rec, storage) = builder.memory().context("opening a Rerun recording stream")?;
        let s = log(&rec, model, r.scenario, &r.runs)?;
        summary.runs += s.runs;
        summary.time_points += s.time_points;
        if i == 0 {
            // The blueprint belongs to the application id: one serves every recording.
            let all: Vec<Run> = recordings.iter().flat_map(|r| r.runs.iter().cloned()).collect();
            send_blueprint(&rec, &all)?;
        }
        streams.push((rec, storage));
    }
    let storages: Vec<&rerun::sink::MemorySinkStorage> = streams.iter().map(|(_, s)| s).collect();
    let bytes = rerun::sink::MemorySinkStorage::concat_memory_sinks_as_bytes(&storages)
        .context("encoding the recording")?;
    Ok((bytes, summary))
}

/// Reject run names that are empty, repeated or not plain entity-path parts.
pub fn check_names(runs: &[Run]) -> Result<()> {
    for (i, r) in runs.iter().enumerate() {
        let ok = !r.name.is_empty()
            && r.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
            && r.name != "scene";
        anyhow::ensure!(ok, "run name '{}': use letters, digits, '-' and '_' (and not 'scene')", r.name);
        anyhow::ensure!(!runs[..i].iter().any(|o| o.name == r.name), "run name '{}' given twice", r.name);
        anyhow::ensure!(!r.trajectory.is_empty(), "run '{}' has an empty trajectory", r.name);
    }
    Ok(())
}

/// Log the scene and the runs to an open recording stream (a file, a viewer, memory).
pub fn log(rec: &RecordingStream, model: &Model, scenario: &Scenario, runs: &[Run]) -> Result<Summary> {
    log_scene(rec, scenario)?;
    let mut time_points = 0;
    for (i, run) in runs.iter().enumerate() {
        log_run(rec, model, scenario, run, color_for(run.name, i))?;
        time_points += run.trajectory.len();
    }
    Ok(Summary { recordings: 1, runs: runs.len(), time_points })
}

fn f3(v: &Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

fn quat(q: &UnitQuaternion<f64>) -> rerun::Quaternion {
    let c = q.coords; // x, y, z, w
    rerun::Quaternion::from_xyzw([c.x as f32, c.y as f32, c.z as f32, c.w as f32])
}

/// Colours of the runs: the workbench's for the experts (VP-STO blue, iLQR magenta), then
/// a fixed cycle.
fn color_for(name: &str, index: usize) -> [u8; 3] {
    const CYCLE: [[u8; 3]; 6] =
        [[30, 90, 240], [205, 30, 170], [20, 170, 200], [240, 140, 20], [40, 160, 60], [150, 90, 220]];
    let base = name.split('-').next().unwrap_or(name);
    match (base, name.ends_with("-net") || name.contains("-net-")) {
        ("vpsto", false) => CYCLE[0],
        ("ilqr", false) => CYCLE[1],
        ("vpsto", true) => CYCLE[2],
        ("oc", true) => CYCLE[3],
        _ => CYCLE[index % CYCLE.len()],
    }
}

fn scene_color(kind: &str) -> rerun::Color {
    match kind {
        "truck" => rerun::Color::from_rgb(150, 40, 30),
        "wall" => rerun::Color::from_rgb(120, 118, 110),
        "tree" => rerun::Color::from_rgb(70, 45, 20),
        _ => rerun::Color::from_unmultiplied_rgba(90, 100, 70, 255),
    }
}

fn log_scene(rec: &RecordingStream, scenario: &Scenario) -> Result<()> {
    rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
    for s in scene_shapes(&scenario.scene()) {
        let path = format!("world/scene/{}/{}", s.kind, s.name);
        let center = f3(&s.pose.translation.vector);
        let rotation = quat(&s.pose.rotation);
        let color = scene_color(s.kind);
        if s.is_cylinder {
            let shape = rerun::Cylinders3D::from_lengths_and_radii(
                [2.0 * s.half_extents.z as f32],
                [s.half_extents.x as f32],
            )
            .with_centers([center])
            .with_quaternions([rotation])
            .with_colors([color])
            .with_fill_mode(rerun::FillMode::Solid);
            rec.log_static(path, &shape)?;
        } else {
            let shape = rerun::Boxes3D::from_centers_and_half_sizes([center], [f3(&s.half_extents)])
                .with_quaternions([rotation])
                .with_colors([color])
                .with_fill_mode(rerun::FillMode::Solid);
            rec.log_static(path, &shape)?;
        }
    }
    let text = serde_json::to_string_pretty(scenario).unwrap_or_default();
    rec.log_static(
        "info/scenario",
        &rerun::TextDocument::from_markdown(format!(
            "## Scenario `{}`\n\n```json\n{text}\n```\n",
            scenario.name
        )),
    )?;
    Ok(())
}

fn log_run(rec: &RecordingStream, model: &Model, scenario: &Scenario, run: &Run, rgb: [u8; 3]) -> Result<()> {
    let traj = run.trajectory;
    let n = traj.len();
    let times = traj.times();
    let time_col = || TimeColumn::new_duration_secs(TIMELINE, times.iter().copied());
    let color = rerun::Color::from_rgb(rgb[0], rgb[1], rgb[2]);
    let root = format!("world/{}", run.name);
    let crane = format!("{root}/crane");

    // Kinematics, clearance and grapple energy at every sample.
    let paths = body_paths(model);
    let nb = model.bodies.len();
    let mut data = Data::new(model);
    let mut checker = CollisionChecker::new(model, &scenario.scene());
    let mut distances = Vec::new();
    let mut translations: Vec<Vec<[f32; 3]>> = vec![Vec::with_capacity(n); nb];
    let mut rotations: Vec<Vec<rerun::Quaternion>> = vec![Vec::with_capacity(n); nb];
    let mut gripper = Vec::with_capacity(n);
    let mut clearance = Vec::with_capacity(n);
    let mut energy = Vec::with_capacity(n);
    for (q, qd) in traj.q.iter().zip(&traj.qd) {
        checker.signed_distances_into(model, &mut data, q, &mut distances);
        clearance.push(distances.iter().map(|d| d.distance).fold(f64::INFINITY, f64::min));
        energy.push(grapple_energy(model, &mut data, q, qd).normalized);
        forward_kinematics(model, &mut data, q);
        gripper.push(f3(&gripper_position(model, &data)));
        for ((t, r), m) in translations.iter_mut().zip(rotations.iter_mut()).zip(&data.parent_m_body) {
            t.push(f3(&m.trans));
            r.push(quat(&UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(
                m.rot,
            ))));
        }
    }

    // The crane: joint transforms per body, static shapes in the body frames.
    for (b, ((body_path, t), r)) in paths.iter().zip(&translations).zip(&rotations).enumerate() {
        let path = format!("{crane}/{body_path}");
        let transform = rerun::Transform3D::update_fields()
            .with_many_translation(t.iter().copied())
            .with_many_quaternion(r.iter().copied());
        rec.send_columns(path.as_str(), [time_col()], transform.columns_of_unit_batches()?)?;
        let children = child_joint_origins(model, b);
        if !children.is_empty() {
            let strips = children.iter().map(|c| vec![[0.0f32; 3], f3(c)]);
            rec.log_static(
                format!("{path}/link"),
                &rerun::LineStrips3D::new(strips).with_colors([color]).with_radii([0.04f32]),
            )?;
        }
    }
    for shape in crane_shapes(model) {
        let path = format!("{crane}/{}/shape_{}", paths[shape.body], shape.name);
        if shape.varies_with_q4() {
            // The telescope cylinder grows with q4: its size and centre change over time.
            let poses: Vec<ShapePose> = traj.q.iter().map(|q| shape.pose(q[3])).collect();
            let r = poses[0].half_extents.x as f32;
            rec.log_static(
                path.as_str(),
                &rerun::Cylinders3D::update_fields()
                    .with_radii([r])
                    .with_colors([color])
                    .with_fill_mode(rerun::FillMode::Solid),
            )?;
            let cyl = rerun::Cylinders3D::update_fields()
                .with_lengths(poses.iter().map(|p| 2.0 * p.half_extents.z as f32))
                .with_centers(poses.iter().map(|p| f3(&p.center)))
                .with_quaternions(poses.iter().map(|p| quat(&p.rotation)));
            rec.send_columns(path.as_str(), [time_col()], cyl.columns_of_unit_batches()?)?;
        } else {
            let p = shape.pose(0.0);
            if p.is_cylinder {
                let cyl = rerun::Cylinders3D::from_lengths_and_radii(
                    [2.0 * p.half_extents.z as f32],
                    [p.half_extents.x as f32],
                )
                .with_centers([f3(&p.center)])
                .with_quaternions([quat(&p.rotation)])
                .with_colors([color])
                .with_fill_mode(rerun::FillMode::Solid);
                rec.log_static(path, &cyl)?;
            } else {
                let bx = rerun::Boxes3D::from_centers_and_half_sizes([f3(&p.center)], [f3(&p.half_extents)])
                    .with_quaternions([quat(&p.rotation)])
                    .with_colors([color])
                    .with_fill_mode(rerun::FillMode::Solid);
                rec.log_static(path, &bx)?;
            }
        }
    }
    rec.log_static(
        format!("{root}/gripper_path"),
        &rerun::LineStrips3D::new([gripper.clone()]).with_colors([color]).with_radii([0.03f32]),
    )?;
    if let Some(goal_qa) = run.goal_qa {
        forward_kinematics(model, &mut data, &hanging_configuration(model, goal_qa));
        let g = f3(&gripper_position(model, &data));
        rec.log_static(
            format!("{root}/goal"),
            &rerun::Points3D::new([g])
                .with_radii([0.15f32])
                .with_colors([rerun::Color::from_rgb(240, 200, 20)])
                .with_labels([format!("goal ({})", run.name)]),
        )?;
    }

    // Plots.
    let plots = format!("plots/{}", run.name);
    let scalar_column = |path: String, values: Vec<f64>, with_times: &[f64]| -> Result<()> {
        let t = TimeColumn::new_duration_secs(TIMELINE, with_times.iter().copied());
        rec.send_columns(path.as_str(), [t], rerun::Scalars::new(values).columns_of_unit_batches()?)?;
        Ok(())
    };
    for (j, name) in Q_NAMES.iter().enumerate() {
        scalar_column(format!("{plots}/q/{name}"), traj.q.iter().map(|q| q[j]).collect(), &times)?;
    }
    for (j, name) in QD_NAMES.iter().enumerate() {
        scalar_column(format!("{plots}/qd/{name}"), traj.qd.iter().map(|v| v[j]).collect(), &times)?;
    }
    if let Some(u) = &traj.u {
        let m = u.len().min(n);
        for (j, name) in U_NAMES.iter().enumerate() {
            scalar_column(format!("{plots}/u/{name}"), u[..m].iter().map(|v| v[j]).collect(), &times[..m])?;
        }
    }
    scalar_column(format!("{plots}/clearance"), clearance, &times)?;
    scalar_column(format!("{plots}/grapple_energy"), energy, &times)?;

    // Text.
    if let Some(text) = &run.settings {
        rec.log_static(
            format!("info/{}/settings", run.name),
            &rerun::TextDocument::from_markdown(format!(
                "## {} settings\n\n```json\n{text}\n```\n",
                run.name
            )),
        )?;
    }
    if let Some(v) = run.validation {
        rec.log_static(
            format!("info/{}/validation", run.name),
            &rerun::TextDocument::from_markdown(validation_markdown(run.name, traj, v)),
        )?;
    }
    Ok(())
}

/// The validation of a run as a small Markdown table.
pub fn validation_markdown(name: &str, traj: &Trajectory, v: &Validation) -> String {
    format!(
        "## {name} validation\n\n| | |\n|---|---|\n\
         | duration | {:.3} s ({} samples, dt {:.3} s) |\n\
         | points checked | {} |\n| collision-free | {} |\n| min clearance | {:.4} m |\n\
         | position violation | {:.4} |\n| velocity ratio | {:.3} |\n| acceleration ratio | {:.3} |\n\
         | goal error | {:.4} m |\n",
        traj.duration(),
        traj.len(),
        traj.dt,
        v.points,
        if v.collision_free { "yes" } else { "**no**" },
        v.min_clearance,
        v.max_position_violation,
        v.max_velocity_ratio,
        v.max_acceleration_ratio,
        v.goal_error
    )
}

/// The viewer layout: the 3D view on the left, per run a tab of joint plots on the right.
/// Runs of the same name (one per recording of a file) share one tab.
pub fn blueprint(runs: &[Run]) -> Blueprint {
    let mut seen: Vec<&str> = Vec::new();
    let tabs: Vec<ContainerLike> = runs
        .iter()
        .filter(|r| {
            let new = !seen.contains(&r.name);
            seen.push(r.name);
            new
        })
        .map(|r| {
            let p = format!("plots/{}", r.name);
            let mut views: Vec<ContainerLike> = vec![
                TimeSeriesView::new(format!("{} joint positions", r.name))
                    .with_origin(format!("{p}/q"))
                    .into(),
                TimeSeriesView::new(format!("{} joint velocities", r.name))
                    .with_origin(format!("{p}/qd"))
                    .into(),
            ];
            if r.trajectory.u.is_some() {
                views.push(
                    TimeSeriesView::new(format!("{} controls", r.name)).with_origin(format!("{p}/u")).into(),
                );
            }
            views.push(
                TimeSeriesView::new(format!("{} clearance, energy", r.name))
                    .with_origin(p.clone())
                    .with_contents([format!("+ /{p}/clearance"), format!("+ /{p}/grapple_energy")])
                    .into(),
            );
            Vertical::new(views).with_name(r.name.to_string()).into()
        })
        .collect();
    let view3d = Spatial3DView::new("crane").with_origin("world");
    Blueprint::new(
        Horizontal::new([view3d.into(), Tabs::new(tabs).into()]).with_column_shares([0.55f32, 0.45]),
    )
}

fn send_blueprint(rec: &RecordingStream, runs: &[Run]) -> Result<()> {
    blueprint(runs)
        .send(rec, BlueprintActivation { make_active: true, make_default: true })
        .context("writing the viewer blueprint")?;
    Ok(())
}
