//! Side-panel and bottom-panel sections, one file each; they edit
//! [`super::state::State`] through its methods and show what core answered.

pub mod files;
pub mod goal;
pub mod metrics;
pub mod planners;
pub mod plots;
#[cfg(not(target_arch = "wasm32"))]
pub mod review;
pub mod scenario;
pub mod timeline;
pub mod view;

/// A problem line in red.
pub(crate) fn problem(ui: &mut egui::Ui, text: &str) {
    ui.colored_label(egui::Color32::from_rgb(190, 20, 20), text);
}
