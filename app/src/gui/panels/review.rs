//! Review section: save the planned runs as a Rerun recording, open them in the Rerun
//! viewer (a separate program: its viewer uses another egui version and cannot be
//! embedded), and publish the scene and the runs on zenoh for the viser bridge.

use super::super::state::State;
use crate::export::Metrics;
use crate::record::{self, Run};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// What this section remembers between frames (kept in egui's memory, so the
/// workbench state needs no field for it).
#[derive(Debug)]
struct Review {
    path: String,
    message: Option<(bool, String)>,
    #[cfg(feature = "publish")]
    publish: Publish,
}

#[cfg(feature = "publish")]
#[derive(Debug)]
struct Publish {
    on: bool,
    endpoint: String,
    session: Option<crate::publish::Publisher>,
    /// Fingerprint of the scene and runs last published ([`content_key`]).
    sent: Option<u64>,
    /// Timeline time of the crane states last published, s.
    sent_time: Option<f64>,
    /// Sequence number of the next state message.
    seq: u64,
    /// Since when every publisher has matched a subscriber (sending waits
    /// [`crate::publish::SETTLE`]).
    matched_since: Option<std::time::Instant>,
    encoder: Option<crate::publish::StateEncoder>,
}

impl Default for Review {
    fn default() -> Self {
        Review {
            path: "craneplan.rrd".to_string(),
            message: None,
            #[cfg(feature = "publish")]
            publish: Publish {
                on: false,
                endpoint: crate::publish::DEFAULT_ENDPOINT.to_string(),
                session: None,
                sent: None,
                sent_time: None,
                seq: 0,
                matched_since: None,
                encoder: None,
            },
        }
    }
}

pub fn show(ui: &mut egui::Ui, state: &mut State) {
    let id = ui.make_persistent_id("review-panel");
    let shared: Arc<Mutex<Review>> =
        ui.data_mut(|d| d.get_temp_mut_or_default::<Arc<Mutex<Review>>>(id).clone());
    let Ok(mut review) = shared.lock() else { return };
    // Publishing goes on while the section is collapsed.
    #[cfg(feature = "publish")]
    if let Err(e) = publish_changes(ui.ctx(), state, &mut review.publish) {
        review.message = Some((false, e));
    }
    // Collapsed by default: the review tools are secondary to planning.
    egui::CollapsingHeader::new("Review").default_open(false).show(ui, |ui| body(ui, state, &mut review));
}

fn body(ui: &mut egui::Ui, state: &State, review: &mut Review) {
    let have_runs = !state.results.is_empty();
    ui.horizontal(|ui| {
        ui.label("File");
        ui.text_edit_singleline(&mut review.path);
    });
    ui.horizontal(|ui| {
        if ui.add_enabled(have_runs, egui::Button::new("Save Rerun recording")).clicked() {
            let path = PathBuf::from(review.path.trim());
            review.message = Some(match save(state, &path) {
                Ok(n) => (true, format!("wrote {} ({n} runs)", path.display())),
                Err(e) => (false, e),
            });
        }
        if ui.add_enabled(have_runs, egui::Button::new("Open in Rerun")).clicked() {
            review.message = Some(open_in_rerun(state));
        }
    });
    if !have_runs {
        ui.weak("plan first: the recording holds the planned runs");
    }
    #[cfg(feature = "publish")]
    {
        let p = &mut review.publish;
        ui.horizontal(|ui| {
            if ui.checkbox(&mut p.on, "Publish on zenoh").changed() && !p.on {
                p.session = None;
                p.sent = None;
                p.sent_time = None;
                p.matched_since = None;
            }
            ui.add_enabled(!p.on, egui::TextEdit::singleline(&mut p.endpoint).desired_width(160.0));
        });
        if p.on && p.session.is_some() {
            ui.weak(format!("scene and {} runs on {} (viser_bridge.py)", state.results.len(), p.endpoint));
        }
    }
    match &review.message {
        Some((true, m)) => {
            ui.label(m);
        }
        Some((false, m)) => super::problem(ui, m),
        None => {}
    }
}

/// Record the workbench's current (not stale) runs into `path`; the number of runs.
fn save(state: &State, path: &Path) -> Result<usize, String> {
    let m = &*state.model;
    let fresh: Vec<_> = state.results.iter().filter(|r| !state.is_stale(r)).collect();
    if fresh.is_empty() {
        return Err("no current runs: the goal or the obstacles changed since planning (re-run)".into());
    }
    // The metrics table's validation where it is done (networks validate on release).
    let metrics: Vec<Metrics> = fresh
        .iter()
        .map(|r| r.metrics.unwrap_or_else(|| Metrics::of(m, &r.problem, &r.outcome.trajectory)))
        .collect();
    let runs: Vec<Run> = fresh
        .iter()
        .zip(&metrics)
        .map(|(r, metrics)| Run {
            name: r.planner.name(),
            trajectory: &r.outcome.trajectory,
            goal_qa: Some(&r.problem.goal_qa),
            validation: Some(&metrics.validation),
            settings: Some(&r.outcome.settings),
        })
        .collect();
    record::save(m, &fresh[0].problem.scenario, &runs, path).map(|s| s.runs).map_err(|e| format!("{e:#}"))
}

/// Save to a temporary recording and start the `rerun` viewer on it.
fn open_in_rerun(state: &State) -> (bool, String) {
    let path = std::env::temp_dir().join(format!("craneplan-review-{}.rrd", std::process::id()));
    if let Err(e) = save(state, &path) {
        return (false, e);
    }
    match std::process::Command::new("rerun").arg(&path).spawn() {
        Ok(mut child) => {
            // Reap the viewer when it is closed (no zombie), off the UI thread.
            std::thread::spawn(move || child.wait());
            (true, format!("opened {} in Rerun", path.display()))
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => (
            false,
            format!(
                "the Rerun viewer is not installed (no `rerun` on PATH): `pip install rerun-sdk==0.36.3` \
                 provides it; the recording is saved at {}",
                path.display()
            ),
        ),
        Err(e) => (false, format!("cannot start rerun: {e}")),
    }
}

/// What the published scene and trajectories depend on: the problem and each result.
#[cfg(feature = "publish")]
fn content_key(state: &State) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    state.problem_revision.hash(&mut h);
    for r in &state.results {
        (r.planner as usize, r.problem_revision, r.outcome.trajectory.len()).hash(&mut h);
        r.outcome.compute_time_s.to_bits().hash(&mut h);
        if let Some(q) = r.outcome.trajectory.q.last() {
            q.iter().for_each(|x| x.to_bits().hash(&mut h));
        }
    }
    h.finish()
}

/// With the toggle on: send the scene and the runs when they changed, and the crane
/// states at the timeline's time whenever it moved (playing or scrubbing).
#[cfg(feature = "publish")]
fn publish_changes(ctx: &egui::Context, state: &State, p: &mut Publish) -> Result<(), String> {
    use crate::publish::{
        Publisher, Role, SETTLE, StateEncoder, check_endpoint, scene_payload, trajectory_payload,
    };
    if !p.on {
        return Ok(());
    }
    if p.session.is_none() {
        let opened = check_endpoint(&p.endpoint).and_then(|()| Publisher::open(&p.endpoint, Role::Connect));
        match opened {
            Ok(s) => p.session = Some(s),
            Err(e) => {
                p.on = false;
                return Err(format!("{e:#}"));
            }
        }
    }
    let Some(session) = p.session.as_mut() else { return Ok(()) };
    for r in &state.results {
        session.declare_planner(r.planner.name()).map_err(|e| format!("{e:#}"))?;
    }
    if !session.matching() {
        // No viewer yet (or a new key not matched): zenoh would drop what we send. Look
        // again shortly, without blocking the UI.
        p.matched_since = None;
        ctx.request_repaint_after(std::time::Duration::from_millis(200));
        return Ok(());
    }
    let since = *p.matched_since.get_or_insert_with(std::time::Instant::now);
    if since.elapsed() < SETTLE {
        ctx.request_repaint_after(SETTLE);
        return Ok(());
    }
    let m = &*state.model;
    let key = content_key(state);
    if p.sent != Some(key) {
        session.put_scene(&scene_payload(m, &state.scenario())).map_err(|e| format!("{e:#}"))?;
        for r in &state.results {
            let doc =
                trajectory_payload(m, r.planner.name(), &r.outcome.trajectory, Some(&r.problem.goal_qa));
            session.put_trajectory(r.planner.name(), &doc).map_err(|e| format!("{e:#}"))?;
        }
        p.sent = Some(key);
        p.sent_time = None;
    }
    let t = state.timeline.time;
    if p.sent_time != Some(t) && !state.results.is_empty() {
        let encoder = p.encoder.get_or_insert_with(|| StateEncoder::new(m));
        for r in &state.results {
            let (q, _) = r.outcome.trajectory.sample(t);
            let doc = encoder.payload(m, r.planner.name(), p.seq, t, &q);
            session.put_state(r.planner.name(), &doc).map_err(|e| format!("{e:#}"))?;
        }
        p.seq += 1;
        p.sent_time = Some(t);
    }
    Ok(())
}
