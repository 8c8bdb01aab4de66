//! Scenario: built-in choice, wall height, tree positions.

use crate::gui::state::State;
use craneplan::scene::{BUILTIN_SCENARIOS, Obstacles, TREE_AREA_X, TREE_AREA_Y, WALL_HEIGHT_RANGE};

pub fn show(ui: &mut egui::Ui, state: &mut State) {
    ui.heading("Scenario");
    ui.horizontal(|ui| {
        for name in BUILTIN_SCENARIOS {
            if ui.selectable_label(state.scenario().name == name, name).clicked()
                && state.scenario().name != name
            {
                state.load_builtin(name);
            }
        }
    });
    match state.obstacles().clone() {
        Obstacles::None => {
            ui.label("Truck only.");
        }
        Obstacles::Wall { height } => {
            let mut h = height;
            let [lo, hi] = WALL_HEIGHT_RANGE;
            let slider = egui::Slider::new(&mut h, lo..=hi).text("wall height [m]").fixed_decimals(2);
            if ui.add(slider).changed() {
                state.set_wall_height(h);
            }
            ui.horizontal_wrapped(|ui| {
                ui.label("training heights:");
                for &p in State::wall_presets() {
                    if ui.small_button(format!("{p:.1}")).clicked() {
                        state.set_wall_height(p);
                    }
                }
            });
            ui.small("Or drag the wall's yellow top edge in the view.");
        }
        Obstacles::Trees { positions } => {
            for (i, [x, y]) in positions.iter().enumerate() {
                let (mut x, mut y) = (*x, *y);
                let mut changed = false;
                ui.horizontal(|ui| {
                    ui.label(format!("tree {}", i + 1));
                    let dx = egui::DragValue::new(&mut x).range(TREE_AREA_X[0]..=TREE_AREA_X[1]).speed(0.05);
                    changed |= ui.add(dx.prefix("x ").suffix(" m").fixed_decimals(2)).changed();
                    let dy = egui::DragValue::new(&mut y).range(TREE_AREA_Y[0]..=TREE_AREA_Y[1]).speed(0.05);
                    changed |= ui.add(dy.prefix("y ").suffix(" m").fixed_decimals(2)).changed();
                });
                if changed {
                    state.set_tree(i, [x, y]);
                }
            }
            ui.small(format!(
                "Drag a tree in the view; centres stay in x in [{}, {}] m, y in [{}, {}] m (yellow frame).",
                TREE_AREA_X[0], TREE_AREA_X[1], TREE_AREA_Y[0], TREE_AREA_Y[1]
            ));
        }
    }
    if let Some((problem, _)) = &state.scene_problem {
        super::problem(ui, problem);
    }
}
