//! Writing a Rerun recording: two 10 s trajectories at 50 Hz (501 samples each, with
//! controls) plus the scene, blueprint and text, to an `.rrd` file (must reach ≤ 0.5 s).
//! Run: `cargo bench -p craneplan-app --bench record`

use craneplan::Model;
use craneplan::kinematics::hanging_configuration;
use craneplan::model::{ActuatedVector, JointVector};
use craneplan::planners::Trajectory;
use craneplan::scene::{Obstacles, Scenario};
use craneplan_app::record::{self, Run};
use criterion::{Criterion, criterion_group, criterion_main};

/// A smooth rest-to-rest motion (cosine blend) from the start to `goal`, `seconds` long.
fn motion(model: &Model, goal: ActuatedVector, seconds: f64) -> Trajectory {
    let dt = 0.02;
    let n = (seconds / dt).round() as usize + 1;
    let a: JointVector = hanging_configuration(model, &model.start_qa);
    let b: JointVector = hanging_configuration(model, &goal);
    let (mut q, mut qd, mut u) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..n {
        let s = k as f64 / (n - 1) as f64;
        let w = 0.5 - 0.5 * (std::f64::consts::PI * s).cos();
        let wd = 0.5 * std::f64::consts::PI * (std::f64::consts::PI * s).sin() / seconds;
        q.push(a + (b - a) * w);
        qd.push((b - a) * wd);
        if k + 1 < n {
            u.push(ActuatedVector::zeros());
        }
    }
    Trajectory { dt, q, qd, u: Some(u) }
}

fn bench(c: &mut Criterion) {
    let model = Model::default_crane();
    let scenario = Scenario {
        name: "bench".into(),
        start_qa: None,
        goal_qa: None,
        obstacles: Obstacles::Wall { height: 1.5 },
    };
    let goal_a = ActuatedVector::from([1.2, 0.1, -0.3, 0.8, 0.0]);
    let goal_b = ActuatedVector::from([2.0, -0.1, -0.5, 1.2, 0.5]);
    let (ta, tb) = (motion(&model, goal_a, 10.0), motion(&model, goal_b, 10.0));
    let runs = [
        Run { name: "vpsto", trajectory: &ta, goal_qa: Some(&goal_a), validation: None, settings: None },
        Run { name: "ilqr", trajectory: &tb, goal_qa: Some(&goal_b), validation: None, settings: None },
    ];
    let path = std::env::temp_dir().join(format!("craneplan-bench-{}.rrd", std::process::id()));
    let mut group = c.benchmark_group("record");
    group.sample_size(10);
    group.bench_function("two_10s_50hz_trajectories", |b| {
        b.iter(|| record::save(&model, &scenario, &runs, &path).expect("recording written"))
    });
    group.finish();
    std::fs::remove_file(&path).ok();
}

criterion_group!(benches, bench);
criterion_main!(benches);
