//! The workbench: side panel (scenario, goal, planners, comparison table, files, view,
//! review), the playback bar with the joint plots below, a status bar and the 3D view.

use super::panels;
use super::state::State;
use super::viewport;
use crate::render::{SceneMesh, scene};
use craneplan::Model;
use std::sync::Arc;

#[derive(Debug)]
pub struct Workbench {
    pub state: State,
    /// The Review section's recording path and zenoh publisher (native only).
    #[cfg(not(target_arch = "wasm32"))]
    pub review: super::review::Review,
    mesh: Option<(u64, Arc<SceneMesh>)>,
}

impl Workbench {
    pub fn new(model: Arc<Model>) -> Workbench {
        Workbench {
            state: State::new(model),
            #[cfg(not(target_arch = "wasm32"))]
            review: Default::default(),
            mesh: None,
        }
    }

    /// The whole UI (used by the window and by the tests' harness).
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        self.state.poll_job();
        #[cfg(not(target_arch = "wasm32"))]
        self.review.update(ui.ctx(), &self.state);
        let end = self.state.playback_end();
        let dt = ui.input(|i| i.stable_dt).min(0.1) as f64;
        if self.state.timeline.advance(dt, end) {
            self.state.revision += 1;
        }
        if self.state.timeline.playing {
            ui.ctx().request_repaint();
        }
        // Dense validation of new network results waits until the user lets go, so that
        // a drag redraws the networks' plans within the frame.
        if self.state.drag.is_none() {
            self.state.update_metrics();
        } else if self.state.results.iter().any(|r| r.metrics.is_none()) {
            // One more frame after the release, to validate what the drag produced.
            ui.ctx().request_repaint();
        }
        egui::Panel::left("controls").default_size(360.0).resizable(true).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| {
                panels::scenario::show(ui, &mut self.state);
                ui.separator();
                panels::goal::show(ui, &mut self.state);
                ui.separator();
                panels::planners::show(ui, &mut self.state);
                ui.separator();
                panels::metrics::show(ui, &self.state);
                ui.separator();
                panels::files::show(ui, &mut self.state);
                ui.separator();
                panels::view::show(ui, &mut self.state);
                // Rerun and zenoh are native-only: the web build has no review section.
                #[cfg(not(target_arch = "wasm32"))]
                {
                    ui.separator();
                    panels::review::show(ui, &self.state, &mut self.review);
                }
            });
        });
        egui::Panel::bottom("status").show(ui, |ui| {
            ui.label(&self.state.status);
        });
        egui::Panel::bottom("playback").resizable(false).show(ui, |ui| {
            panels::timeline::show(ui, &mut self.state);
            panels::plots::show(ui, &mut self.state);
        });
        egui::CentralPanel::default().frame(egui::Frame::NONE).show(ui, |ui| {
            let mesh = self.mesh_now();
            viewport::show(ui, &mut self.state, mesh);
        });
    }

    /// The scene mesh for the current state (rebuilt only when the state changed).
    fn mesh_now(&mut self) -> Arc<SceneMesh> {
        let rev = self.state.revision;
        match &self.mesh {
            Some((r, m)) if *r == rev => m.clone(),
            _ => {
                let m = Arc::new(scene::build(&self.state.model, &self.state.scene_spec()));
                self.mesh = Some((rev, m.clone()));
                m
            }
        }
    }
}

impl eframe::App for Workbench {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        Workbench::ui(self, ui);
    }
}
