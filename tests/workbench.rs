//! The workbench UI driven through egui_kittest with its wgpu renderer: the real panels
//! and the real 3D view, pointer events at the places where the scene's objects appear.
//! Snapshots are compared with tests/snapshots/NAME.png (diff images written on
//! failure); update them with `UPDATE_SNAPSHOTS=1 cargo test -p craneplan-app --test
//! workbench` and look at them.

use craneplan::Model;
use craneplan::scene::{Obstacles, WALL_CENTER_XY};
use craneplan_app::gui::Workbench;
use craneplan_app::gui::viewport::{register, world_to_screen};
use egui::{Event, Modifiers, PointerButton, Pos2};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use egui_kittest::wgpu::{WgpuTestRenderer, create_render_state, default_wgpu_setup};
use nalgebra::Vector3;
use std::path::Path;
use std::sync::Arc;

fn harness() -> Harness<'static, Workbench> {
    let rs = create_render_state(default_wgpu_setup(), egui_wgpu::RendererOptions::PREDICTABLE);
    register(&rs);
    Harness::builder()
        .with_size([1200.0, 720.0])
        .renderer(WgpuTestRenderer::from_render_state(rs))
        .build_ui_state(
            |ui, app: &mut Workbench| app.ui(ui),
            Workbench::new(Arc::new(Model::default_crane())),
        )
}

fn options() -> egui_kittest::SnapshotOptions {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/snapshots");
    // The 3D view is a software-rasterised image: allow 0.3 % of the pixels to differ.
    egui_kittest::SnapshotOptions::new().output_path(dir).threshold(0.6).max_failed_pixels(2600)
}

fn screen(h: &Harness<'_, Workbench>, p: Vector3<f64>) -> Pos2 {
    let state = &h.state().state;
    world_to_screen(state, state.view_rect.expect("view drawn"), &p).expect("point in front of the camera")
}

fn press(h: &mut Harness<'_, Workbench>, at: Pos2, pressed: bool) {
    h.event(Event::PointerButton {
        pos: at,
        button: PointerButton::Primary,
        pressed,
        modifiers: Modifiers::NONE,
    });
}

/// Press at `from`, move in steps to `to`, release.
fn drag(h: &mut Harness<'_, Workbench>, from: Pos2, to: Pos2) {
    h.event(Event::PointerMoved(from));
    h.step();
    press(h, from, true);
    h.step();
    for i in 1..=8 {
        h.event(Event::PointerMoved(from + (to - from) * (i as f32 / 8.0)));
        h.step();
    }
    press(h, to, false);
    h.step();
    h.event(Event::PointerGone);
    h.run();
}

fn click(h: &mut Harness<'_, Workbench>, at: Pos2) {
    h.event(Event::PointerMoved(at));
    h.step();
    press(h, at, true);
    h.step();
    press(h, at, false);
    h.step();
    h.event(Event::PointerGone);
    h.run();
}

#[test]
fn place_a_tree() {
    let mut h = harness();
    h.run();
    h.get_by_label("trees").click();
    h.run();
    let Obstacles::Trees { positions } = h.state().state.obstacles.clone() else { panic!("trees loaded") };
    let [x, y] = positions[1];
    let from = screen(&h, Vector3::new(x, y, 1.0));
    // Drag it along the ground to (5.5, 4.0); the pointer path is projected on z = 0.
    let to = screen(&h, Vector3::new(5.5, 4.0, 0.0));
    let grab_offset = from - screen(&h, Vector3::new(x, y, 0.0));
    drag(&mut h, from, to + grab_offset);
    let Obstacles::Trees { positions } = h.state().state.obstacles.clone() else { panic!() };
    let moved = positions[1];
    assert!((moved[0] - x).abs() + (moved[1] - y).abs() > 0.5, "tree 2 moved from ({x}, {y}) to {moved:?}");
    assert_eq!(positions[0], [1.5, 4.0], "tree 1 untouched");
    h.snapshot_options("workbench_tree_placed", &options());
}

#[test]
fn move_the_wall() {
    let mut h = harness();
    h.run();
    let Obstacles::Wall { height } = h.state().state.obstacles else { panic!("wall is the default") };
    let [cx, cy] = WALL_CENTER_XY;
    let from = screen(&h, Vector3::new(cx + 1.0, cy, height));
    let to = screen(&h, Vector3::new(cx + 1.0, cy, 3.0));
    drag(&mut h, from, to);
    let Obstacles::Wall { height: new } = h.state().state.obstacles else { panic!() };
    assert!((new - 3.0).abs() < 0.15, "wall dragged from {height} m to {new} m, wanted ≈ 3 m");
    h.snapshot_options("workbench_wall_moved", &options());
}

#[test]
fn pick_a_goal() {
    let mut h = harness();
    h.run();
    let target = Vector3::new(4.0, 5.5, 0.0);
    let at = screen(&h, target);
    click(&mut h, at);
    let goal = &h.state().state.goal;
    assert!(goal.problem.is_none(), "valid goal: {:?}", goal.problem);
    let reached = goal.reached.expect("IK solved");
    assert!((reached.x - 4.0).abs() < 0.1 && (reached.y - 5.5).abs() < 0.1, "goal at {reached:?}");
    assert!(goal.qa.is_some(), "ghost crane configuration");
    h.snapshot_options("workbench_goal_picked", &options());
}

#[test]
fn unreachable_goal_is_explained_in_place() {
    let mut h = harness();
    h.run();
    h.state_mut().state.set_goal_target(Vector3::new(14.0, 9.0, 1.0));
    h.run();
    let p = h.state().state.goal.problem.clone().expect("unreachable");
    assert!(p.contains("unreachable"), "{p}");
}

/// The shipped defaults open with a solved, valid goal: the ghost crane is there and the
/// planners can run without any edit.
#[test]
fn defaults_open_with_a_valid_goal() {
    let s = craneplan_app::gui::state::State::new(std::sync::Arc::new(Model::default_crane()));
    assert!(s.goal_valid(), "default goal: {:?}", s.goal.problem);
    assert!(s.goal.qa.is_some());
}
