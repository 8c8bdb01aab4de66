//! Goal: gripper position (solved by core's IK) or joint sliders; the check's verdict.

use crate::gui::state::{GoalInput, State};
use craneplan::model::ACTUATED;
use nalgebra::Vector3;

const NAMES: [&str; 5] =
    ["q1 slew [rad]", "q2 boom [rad]", "q3 jib [rad]", "q4 telescope [m]", "q7 rotator [rad]"];

pub fn show(ui: &mut egui::Ui, state: &mut State) {
    ui.heading("Goal");
    ui.horizontal(|ui| {
        ui.radio_value(&mut state.goal.input, GoalInput::Position, "gripper position");
        ui.radio_value(&mut state.goal.input, GoalInput::Joints, "joints");
    });
    match state.goal.input {
        GoalInput::Position => {
            let mut t = state.goal.target;
            let mut changed = false;
            ui.horizontal(|ui| {
                for (i, axis) in ["X", "Y", "Z"].iter().enumerate() {
                    let dv = egui::DragValue::new(&mut t[i]).speed(0.05).fixed_decimals(2);
                    changed |= ui.add(dv.prefix(format!("{axis} ")).suffix(" m")).changed();
                }
            });
            let mut z = t.z;
            if ui.add(egui::Slider::new(&mut z, 0.0..=9.0).text("height [m]").fixed_decimals(2)).changed() {
                t.z = z;
                changed = true;
            }
            if changed {
                state.set_goal_target(Vector3::new(t.x, t.y, t.z.max(0.0)));
            }
            ui.small("Click the ground in the view to place it; drag its arrows for the height.");
        }
        GoalInput::Joints => {
            let mut qa = state.goal.qa.unwrap_or(state.start_qa());
            let mut changed = false;
            let limits = &state.model.limits;
            for (i, &j) in ACTUATED.iter().enumerate() {
                let range = limits.position_lower[j]..=limits.position_upper[j];
                changed |=
                    ui.add(egui::Slider::new(&mut qa[i], range).text(NAMES[i]).fixed_decimals(3)).changed();
            }
            if changed {
                state.set_goal_joints(qa);
            }
        }
    }
    match (&state.goal.problem, &state.goal.qa, &state.goal.reached) {
        (Some(p), _, _) => super::problem(ui, p),
        (None, Some(qa), Some(r)) => {
            ui.label(format!("gripper at ({:.2}, {:.2}, {:.2}) m — valid goal", r.x, r.y, r.z));
            ui.small(format!(
                "q1..q4, q7 = {:.3}, {:.3}, {:.3}, {:.3}, {:.3}",
                qa[0], qa[1], qa[2], qa[3], qa[4]
            ));
        }
        _ => {}
    }
}
