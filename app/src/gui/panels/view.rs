//! View: camera presets, collision-body overlay, controls.

use crate::gui::state::State;
use crate::render::{Camera, ViewPreset};

pub fn show(ui: &mut egui::Ui, state: &mut State) {
    ui.heading("View");
    ui.horizontal(|ui| {
        for (label, preset) in
            [("Iso", ViewPreset::Iso), ("Top", ViewPreset::Top), ("Side", ViewPreset::Side)]
        {
            if ui.button(label).clicked() {
                state.camera = Camera::preset(preset);
            }
        }
    });
    if ui.checkbox(&mut state.show_collision, "show collision bodies").changed() {
        state.revision += 1;
    }
    ui.small("Drag: orbit · right/middle drag: pan · wheel: zoom");
}
