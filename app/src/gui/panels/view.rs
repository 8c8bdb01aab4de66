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
    let swing = ui.checkbox(&mut state.simulate_swing, "simulate swing").on_hover_text(
        "play VP-STO's and the via-point net's plans with the grapple swinging as the \
         under-actuated dynamics (4.9) make it, not hanging still (iLQR-MPC and the control \
         net plan with the swing already)",
    );
    if swing.changed() {
        state.revision += 1;
    }
    ui.small("Drag: orbit · right/middle drag: pan · wheel: zoom");
}
