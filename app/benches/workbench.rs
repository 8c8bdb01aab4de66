//! The CPU work of one workbench frame while the user drags the goal: core's IK and goal
//! check, the networks re-run (via-point net; control-net rollout where one is shipped),
//! their gripper paths, and the scene mesh rebuilt with every crane and path. The GPU
//! part (rasterising the mesh) is measured by `craneplan render --frames N --json`.
//!
//! `taskset -c 1 cargo bench -p craneplan-app --bench workbench -- --warm-up-time 1 --measurement-time 3`

use craneplan::Model;
use craneplan_app::gui::state::State;
use craneplan_app::render::scene;
use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;
use std::hint::black_box;
use std::sync::Arc;

fn state(scenario: &str) -> State {
    let mut s = State::new(Arc::new(Model::default_crane()));
    s.load_builtin(scenario);
    s.set_goal_target(Vector3::new(3.0, 5.0, 1.5));
    assert!(s.goal_valid(), "{scenario}: {:?}", s.goal.problem);
    s
}

fn drag(c: &mut Criterion) {
    let mut g = c.benchmark_group("drag");
    for scenario in ["wall", "none"] {
        let mut s = state(scenario);
        let mut k = 0u32;
        // One pointer move of a goal-height drag: alternate between two heights so that
        // every call really re-solves and re-plans.
        g.bench_function(format!("goal_move_replan/{scenario}"), |b| {
            b.iter(|| {
                k += 1;
                s.set_goal_target(Vector3::new(3.0, 5.0, 1.5 + 0.01 * (k % 2) as f64));
                black_box(s.results.len())
            })
        });
        g.bench_function(format!("scene_mesh/{scenario}"), |b| {
            b.iter(|| black_box(scene::build(&s.model, &s.scene_spec()).triangle_count()))
        });
        g.bench_function(format!("frame_cpu/{scenario}"), |b| {
            b.iter(|| {
                k += 1;
                s.set_goal_target(Vector3::new(3.0, 5.0, 1.5 + 0.01 * (k % 2) as f64));
                black_box(scene::build(&s.model, &s.scene_spec()).triangle_count())
            })
        });
    }
    g.finish();
}

criterion_group!(benches, drag);
criterion_main!(benches);
