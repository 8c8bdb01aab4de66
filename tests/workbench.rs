//! The workbench UI driven through egui_kittest with its wgpu renderer: the real panels
//! and the real 3D view, pointer events at the places where the scene's objects appear.
//! Snapshots are compared with tests/snapshots/NAME.png (diff images written on
//! failure); update them with `UPDATE_SNAPSHOTS=1 cargo test -p craneplan-app --test
//! workbench` and look at them.

use craneplan::Model;
use craneplan::kinematics::{forward_kinematics, gripper_position, hanging_configuration};
use craneplan::model::{ACTUATED, Data, JointVector};
use craneplan::scene::{Obstacles, WALL_CENTER_XY};
use craneplan_app::gui::Workbench;
use craneplan_app::gui::state::{Planner, State};
use craneplan_app::gui::viewport::{register, world_to_screen};
use egui::{Event, Modifiers, PointerButton, Pos2};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use egui_kittest::wgpu::{WgpuTestRenderer, create_render_state, default_wgpu_setup};
use nalgebra::Vector3;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

fn harness() -> Harness<'static, Workbench> {
    harness_sized([1200.0, 720.0])
}

fn harness_sized(size: [f32; 2]) -> Harness<'static, Workbench> {
    let rs = create_render_state(default_wgpu_setup(), egui_wgpu::RendererOptions::PREDICTABLE);
    register(&rs);
    Harness::builder().with_size(size).renderer(WgpuTestRenderer::from_render_state(rs)).build_ui_state(
        |ui, app: &mut Workbench| app.ui(ui),
        Workbench::new(Arc::new(Model::default_crane())),
    )
}

fn options() -> egui_kittest::SnapshotOptions {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/snapshots");
    // The 3D view is a software-rasterised image: allow 0.3 % of the pixels to differ.
    egui_kittest::SnapshotOptions::new().output_path(dir).threshold(0.6).max_failed_pixels(2600)
}

/// Compute times differ from run to run, and the panels print them (result lines, the
/// metrics table, the status bar). Before a snapshot they are set to fixed values, so that
/// the image compares what is drawn, not how fast this machine was.
fn snapshot(h: &mut Harness<'_, Workbench>, name: &str) {
    let s = &mut h.state_mut().state;
    for r in &mut s.results {
        r.outcome.compute_time_s = if r.planner.policy().is_some() { 40e-6 } else { 0.5 };
    }
    if let Some(r) = s.results.iter().find(|r| s.status.starts_with(&format!("{}:", r.planner.label()))) {
        s.status = format!("{}: {}", r.planner.label(), r.summary());
    }
    s.revision += 1;
    h.run();
    h.snapshot_options(name, &options());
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
    let Obstacles::Trees { positions } = h.state().state.obstacles().clone() else { panic!("trees loaded") };
    let [x, y] = positions[1];
    let from = screen(&h, Vector3::new(x, y, 1.0));
    // Drag it along the ground to (5.5, 4.0); the pointer path is projected on z = 0.
    let to = screen(&h, Vector3::new(5.5, 4.0, 0.0));
    let grab_offset = from - screen(&h, Vector3::new(x, y, 0.0));
    drag(&mut h, from, to + grab_offset);
    let Obstacles::Trees { positions } = h.state().state.obstacles().clone() else { panic!() };
    let moved = positions[1];
    assert!((moved[0] - x).abs() + (moved[1] - y).abs() > 0.5, "tree 2 moved from ({x}, {y}) to {moved:?}");
    assert_eq!(positions[0], [1.5, 4.0], "tree 1 untouched");
    snapshot(&mut h, "workbench_tree_placed");
}

#[test]
fn move_the_wall() {
    let mut h = harness();
    h.run();
    let &Obstacles::Wall { height } = h.state().state.obstacles() else { panic!("wall is the default") };
    let [cx, cy] = WALL_CENTER_XY;
    let from = screen(&h, Vector3::new(cx + 1.0, cy, height));
    let to = screen(&h, Vector3::new(cx + 1.0, cy, 3.0));
    drag(&mut h, from, to);
    let &Obstacles::Wall { height: new } = h.state().state.obstacles() else { panic!() };
    assert!((new - 3.0).abs() < 0.15, "wall dragged from {height} m to {new} m, wanted ≈ 3 m");
    snapshot(&mut h, "workbench_wall_moved");
}

#[test]
fn pick_a_goal() {
    let mut h = harness();
    h.run();
    let target = Vector3::new(4.0, 5.5, 0.0);
    let rect = h.state().state.view_rect;
    let at = screen(&h, target);
    click(&mut h, at);
    assert_eq!(h.state().state.view_rect, rect, "the layout is stable between frames");
    let goal = &h.state().state.goal;
    assert!(goal.problem.is_none(), "valid goal: {:?}", goal.problem);
    let reached = goal.reached.expect("IK solved");
    assert!((reached.x - 4.0).abs() < 0.1 && (reached.y - 5.5).abs() < 0.1, "goal at {reached:?}");
    assert!(goal.qa.is_some(), "ghost crane configuration");
    snapshot(&mut h, "workbench_goal_picked");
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

fn gripper(m: &Model, q: &JointVector) -> Vector3<f64> {
    let mut data = Data::new(m);
    forward_kinematics(m, &mut data, q);
    gripper_position(m, &data)
}

/// Run an expert to completion on the state's worker thread, as the window would.
fn plan_expert(state: &mut State, planner: Planner) {
    state.start_plan(planner, || {});
    let t0 = Instant::now();
    while state.job.is_some() {
        assert!(t0.elapsed() < Duration::from_secs(600), "{planner:?} did not finish");
        std::thread::sleep(Duration::from_millis(20));
        state.poll_job();
    }
    assert!(state.result(planner).is_some(), "{planner:?} failed: {}", state.status);
}

/// The compare view: VP-STO and the via-point net on the default wall problem, both
/// cranes drawn part-way along their motions, joint plots and the metrics table.
#[test]
fn compare_an_expert_with_the_network() {
    let mut h = harness_sized([1400.0, 860.0]);
    h.run();
    let s = &h.state().state;
    let net = s.result(Planner::VpstoNet).expect("the via-point net ran on the default goal").clone();
    // The wall has a shipped control net too: it ran on the same goal. This view compares
    // VP-STO with its imitator, so the control net's result is cleared.
    assert!(s.network_problem[1].is_none(), "{:?}", s.network_problem[1]);
    assert!(s.result(Planner::OcNet).is_some(), "the control net ran on the default goal");
    h.state_mut().state.results.retain(|r| r.planner != Planner::OcNet);
    plan_expert(&mut h.state_mut().state, Planner::Vpsto);
    let s = &mut h.state_mut().state;
    s.update_metrics();
    let m = s.model.clone();
    let goal_qa = s.goal.qa.unwrap();
    let goal_at = s.goal.reached.unwrap();
    for planner in [Planner::Vpsto, Planner::VpstoNet] {
        let r = s.result(planner).unwrap();
        assert!(!s.is_stale(r), "{planner:?} planned for this problem");
        let t = &r.outcome.trajectory;
        let (first, last) = (t.q[0], *t.q.last().unwrap());
        for (i, &j) in ACTUATED.iter().enumerate() {
            assert!((first[j] - s.start_qa()[i]).abs() < 1e-6, "{planner:?} starts at the start");
            assert!((last[j] - goal_qa[i]).abs() < 2e-3, "{planner:?} ends at the goal (joint {j})");
        }
        let metrics = r.metrics.clone().expect("validated");
        assert!(metrics.validation.goal_error < 0.05, "{planner:?}: {}", metrics.validation.goal_error);
        assert!(
            metrics.final_energy >= 0.0 && metrics.final_energy < 0.05,
            "{planner:?} ends nearly at rest"
        );
    }
    assert_eq!(s.result(Planner::VpstoNet).unwrap().outcome.trajectory.q, net.outcome.trajectory.q);
    // Playback: at the end both cranes hold the grapple at the goal; part-way they differ.
    let end = s.playback_end();
    s.timeline.playing = false;
    s.timeline.scrub(end, end);
    let spec = s.scene_spec();
    assert!(!spec.show_crane && spec.cranes.len() == 2, "one crane per result");
    for (q, _) in &spec.cranes {
        assert!((gripper(&m, q) - goal_at).norm() < 0.05, "crane at the end holds the grapple at the goal");
    }
    s.timeline.scrub(0.4 * end, end);
    s.revision += 1;
    let spec = s.scene_spec();
    assert!((gripper(&m, &spec.cranes[0].0) - gripper(&m, &spec.cranes[1].0)).norm() > 0.01);
    assert_ne!(spec.cranes[0].1, spec.cranes[1].1, "each crane in its own colour");
    // Simulate swing: the cranes play the swing-aware replay: the same actuated joints,
    // the grapple swinging (VP-STO plans it hanging, so q5 or q6 differ part-way).
    let hanging = spec.cranes.clone();
    s.simulate_swing = true;
    let swinging = s.scene_spec().cranes;
    for ((qh, _), (qs, _)) in hanging.iter().zip(&swinging) {
        for &j in &ACTUATED {
            assert!((qh[j] - qs[j]).abs() < 1e-9, "actuated joints as planned");
        }
    }
    let swing_of =
        |k: usize| (hanging[k].0[4] - swinging[k].0[4]).abs().max((hanging[k].0[5] - swinging[k].0[5]).abs());
    assert!(swing_of(0) > 1e-3, "the VP-STO grapple swings part-way: {}", swing_of(0));
    let sw = s.result(Planner::Vpsto).unwrap().metrics.as_ref().unwrap().swing.as_ref().unwrap();
    assert!(sw.report.max_swing_rad > 0.0 && sw.report.max_swing_rad.is_finite());
    s.simulate_swing = false;
    h.run();
    assert!(h.query_by_label("grapple energy left").is_some(), "metrics table shown");
    assert!(h.query_by_label("… grapple swinging").is_some(), "swing-aware verdict shown");
    assert!(h.query_by_label("q2 boom rate [rad/s]").is_some(), "velocity plots shown");
    snapshot(&mut h, "workbench_compare");
}

/// Dragging the goal's height handle re-plans the network in the frame of every pointer
/// move: its plan always ends at the goal shown. Validation waits for the release.
#[test]
fn dragging_the_goal_replans_the_network_each_frame() {
    let mut h = harness();
    h.run();
    let m = h.state().state.model.clone();
    let g = h.state().state.goal.reached.unwrap();
    let (from, to) = (screen(&h, g), screen(&h, g + Vector3::new(0.0, 0.0, 0.8)));
    h.event(Event::PointerMoved(from));
    h.step();
    press(&mut h, from, true);
    h.step();
    let mut heights = Vec::new();
    for i in 1..=6 {
        h.event(Event::PointerMoved(from + (to - from) * (i as f32 / 6.0)));
        h.step();
        let s = &h.state().state;
        if s.drag.is_none() {
            continue; // egui decides on a drag once the pointer moved far enough
        }
        assert_eq!(s.drag, Some(craneplan_app::gui::state::Drag::GoalHeight), "move {i}");
        let r = s.result(Planner::VpstoNet).expect("network result");
        assert!(!s.is_stale(r), "move {i}: the network's plan is for the goal shown");
        assert_eq!(Some(r.problem.goal_qa), s.goal.qa, "move {i}");
        let end = *r.outcome.trajectory.q.last().unwrap();
        let reached = s.goal.reached.unwrap();
        assert!((gripper(&m, &end) - reached).norm() < 0.02, "move {i}: path ends at the goal");
        assert!((r.path.last().unwrap() - reached).norm() < 0.02, "move {i}: drawn path ends at the goal");
        assert!(r.metrics.is_none(), "validation waits for the release");
        heights.push(reached.z);
    }
    press(&mut h, to, false);
    h.step();
    h.event(Event::PointerGone);
    h.run();
    h.step();
    assert!(heights.len() >= 4, "most moves were part of the drag: {heights:?}");
    assert!(heights.last().unwrap() - heights[0] > 0.3, "goal raised: {heights:?}");
    let s = &mut h.state_mut().state;
    assert!(s.result(Planner::VpstoNet).unwrap().metrics.is_some(), "validated after the release");
    // With live re-planning off, an edit leaves the old result stale.
    s.live_networks = false;
    s.set_wall_height(2.0);
    assert!(s.is_stale(s.result(Planner::VpstoNet).unwrap()));
}

/// Files: scenario round trip, JSON + CSV export, a network of the wrong shape refused
/// with the reason, a screenshot of the view.
#[test]
fn files_round_trip_and_network_shape_errors() {
    let dir = std::env::temp_dir().join(format!("craneplan-wb-files-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut s = State::new(Arc::new(Model::default_crane()));
    s.set_wall_height(1.7);
    let goal = s.goal.qa.unwrap();
    let file = dir.join("scene.toml");
    s.save_scenario(&file).unwrap();
    s.set_wall_height(3.0);
    s.set_goal_target(Vector3::new(4.0, 5.5, 1.5));
    s.open_scenario(&file).unwrap();
    assert_eq!(s.obstacles(), &Obstacles::Wall { height: 1.7 });
    assert!((s.goal.qa.unwrap() - goal).norm() < 1e-12, "goal restored");
    assert!(s.open_scenario(&dir.join("missing.toml")).unwrap_err().contains("missing.toml"));

    let base = dir.join("run");
    let written = craneplan_app::gui::panels::files::export_results(&mut s, base.to_str().unwrap()).unwrap();
    assert_eq!(written.len(), 4, "JSON and CSV of both networks' plans: {written:?}");
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&written[0]).unwrap()).unwrap();
    assert_eq!(doc["format"], "craneplan.trajectory/2");
    assert_eq!(doc["planner"], "vpsto-net");
    let csv = std::fs::read_to_string(&written[1]).unwrap();
    assert_eq!(csv.lines().count(), doc["t"].as_array().unwrap().len() + 1, "header + one row per sample");

    // The none scenario's net has no wall input: refused, saying so; the result stays.
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/models");
    let e = s.load_network(
        craneplan::learning::features::Policy::ViaPoint,
        &models.join("via-point-none.safetensors"),
    );
    let e = e.unwrap_err();
    assert!(e.contains("inputs") && e.contains("needs"), "{e}");
    let e = s.load_network(
        craneplan::learning::features::Policy::ViaPoint,
        &models.join("control-none.safetensors"),
    );
    assert!(e.unwrap_err().contains("policy"));
    let ok = s.load_network(
        craneplan::learning::features::Policy::ViaPoint,
        &models.join("via-point-wall.safetensors"),
    );
    assert!(ok.is_ok(), "{ok:?}");
    assert!(
        s.result(Planner::VpstoNet)
            .unwrap()
            .network
            .as_deref()
            .unwrap()
            .ends_with("via-point-wall.safetensors")
    );

    let shot = dir.join("shot.png");
    s.screenshot(&shot, [320, 180]).unwrap();
    let img = image::open(&shot).unwrap().to_rgba8();
    assert_eq!(img.dimensions(), (320, 180));
    let first = img.get_pixel(0, 0);
    assert!(img.pixels().filter(|p| *p != first).count() > 320 * 180 / 4, "the scene is drawn");
    std::fs::remove_dir_all(&dir).ok();
}

/// The start crane is drawn when nothing was planned; playback starts at the start pose.
#[test]
fn playback_starts_at_the_start_pose() {
    let mut s = State::new(Arc::new(Model::default_crane()));
    let m = s.model.clone();
    let start = gripper(&m, &hanging_configuration(&m, &s.start_qa()));
    assert!(s.result(Planner::VpstoNet).is_some());
    s.timeline.restart();
    let spec = s.scene_spec();
    assert!((gripper(&m, &spec.cranes[0].0) - start).norm() < 1e-6);
    let end = s.playback_end();
    s.timeline.advance(end * 0.5, end);
    let mid = gripper(&m, &s.scene_spec().cranes[0].0);
    assert!((mid - start).norm() > 0.1, "the crane moved at half time");
    s.results.clear();
    assert!(s.scene_spec().show_crane);
}

/// Playing in the window: the timeline advances frame by frame and keeps playing (the
/// scrubber must not re-round the time every frame, which would pause it).
#[test]
fn playback_plays_in_the_ui() {
    let mut h = harness();
    h.run();
    h.state_mut().state.timeline.restart();
    for _ in 0..4 {
        h.step();
    }
    let t = h.state().state.timeline;
    assert!(t.playing, "still playing");
    assert!(t.time > 0.0, "time advanced: {}", t.time);
    h.state_mut().state.timeline.playing = false;
    h.run();
}
