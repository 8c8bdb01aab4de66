//! Review section: save the planned runs as a Rerun recording, open them in the Rerun
//! viewer (a separate program: its viewer uses another egui version and cannot be
//! embedded), and publish the scene and the runs on zenoh for the viser bridge.

use super::super::state::State;
use crate::record::{self, Run};
use craneplan::collision::CollisionChecker;
use craneplan::planners::validation::validate;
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
    /// State revision last published.
    sent: Option<u64>,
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
            },
        }
    }
}

pub fn show(ui: &mut egui::Ui, state: &mut State) {
    let id = ui.id().with("review-panel");
    let shared: Arc<Mutex<Review>> =
        ui.data_mut(|d| d.get_temp_mut_or_default::<Arc<Mutex<Review>>>(id).clone());
    let Ok(mut review) = shared.lock() else { return };
    // Publishing goes on while the section is collapsed.
    #[cfg(feature = "publish")]
    if let Err(e) = publish_changes(state, &mut review.publish) {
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

/// Record every planned run of the workbench into `path`; the number of runs.
fn save(state: &State, path: &Path) -> Result<usize, String> {
    let m = &*state.model;
    let scenario = state.scenario();
    let mut checker = CollisionChecker::new(m, &scenario.scene());
    let goal = state.goal.qa;
    let validations: Vec<_> =
        state.results.iter().map(|r| goal.map(|g| validate(m, &mut checker, &r.trajectory, &g))).collect();
    let runs: Vec<Run> = state
        .results
        .iter()
        .zip(&validations)
        .map(|(r, v)| Run {
            name: r.planner.name(),
            trajectory: &r.trajectory,
            goal_qa: goal.as_ref(),
            validation: v.as_ref(),
            settings: None,
        })
        .collect();
    record::save(m, &scenario, &runs, path).map(|s| s.runs).map_err(|e| format!("{e:#}"))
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

/// Send the scene and the runs when the workbench state changed (and the toggle is on).
#[cfg(feature = "publish")]
fn publish_changes(state: &State, p: &mut Publish) -> Result<(), String> {
    use crate::publish::{Publisher, Role, check_endpoint, scene_payload, trajectory_payload};
    if !p.on || p.sent == Some(state.revision) {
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
    let m = &*state.model;
    session.put_scene(&scene_payload(m, &state.scenario())).map_err(|e| format!("{e:#}"))?;
    for r in &state.results {
        let doc = trajectory_payload(m, r.planner.name(), &r.trajectory, state.goal.qa.as_ref());
        session.put_trajectory(r.planner.name(), &doc).map_err(|e| format!("{e:#}"))?;
    }
    p.sent = Some(state.revision);
    Ok(())
}
