//! The playback bar: play/pause, the time scrubber, speed and loop.

use crate::gui::playback::SPEEDS;
use crate::gui::state::State;

pub fn show(ui: &mut egui::Ui, state: &mut State) {
    let end = state.playback_end();
    ui.horizontal(|ui| {
        let tl = &mut state.timeline;
        let label = if tl.playing { "Pause" } else { "Play" };
        if ui.add_enabled(end > 0.0, egui::Button::new(label)).clicked() {
            if !tl.playing && tl.time >= end {
                tl.time = 0.0;
            }
            tl.playing = !tl.playing;
        }
        let mut t = tl.time;
        // No clamping: a clamping slider re-rounds the value every frame (to its 2 decimals)
        // and reports that as a change, which would pause playback at once.
        let slider = egui::Slider::new(&mut t, 0.0..=end.max(0.01))
            .text("s")
            .fixed_decimals(2)
            .clamping(egui::SliderClamping::Never);
        if ui.add_enabled(end > 0.0, slider).changed() {
            tl.scrub(t, end);
            tl.playing = false;
            state.revision += 1;
        }
        let tl = &mut state.timeline;
        egui::ComboBox::from_label("speed").selected_text(format!("{}×", tl.speed)).width(60.0).show_ui(
            ui,
            |ui| {
                for s in SPEEDS {
                    ui.selectable_value(&mut tl.speed, s, format!("{s}×"));
                }
            },
        );
        ui.checkbox(&mut tl.looping, "loop");
        if end == 0.0 {
            ui.small("Run a planner to play its motion.");
        }
    });
}
