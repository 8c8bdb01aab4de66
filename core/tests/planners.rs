//! Shared planner pieces: goal sampling, trajectory interpolation, dense validation.

use craneplan::collision::CollisionChecker;
use craneplan::kinematics::{forward_kinematics, gripper_position, hanging_configuration};
use craneplan::model::{ActuatedVector, Data, JointVector, Model};
use craneplan::planners::goals::{GOAL_CLEARANCE, GoalError, GoalSampler, WORK_AREA, check_goal};
use craneplan::planners::validation::{MIN_VALIDATION_POINTS, validate};
use craneplan::planners::{StopKind, Trajectory};
use craneplan::scene::Scenario;

#[test]
fn sampled_goals_are_valid_and_reproducible() {
    let model = Model::default_crane();
    for scenario in [Scenario::none(), Scenario::wall(2.0), Scenario::builtin("trees").unwrap()] {
        let scene = scenario.scene();
        let goals: Vec<ActuatedVector> = {
            let mut s = GoalSampler::new(&model, &scene, 42);
            (0..20).map(|_| s.sample().unwrap()).collect()
        };
        let again: Vec<ActuatedVector> = {
            let mut s = GoalSampler::new(&model, &scene, 42);
            (0..20).map(|_| s.sample().unwrap()).collect()
        };
        assert_eq!(goals, again, "same seed, same goals");
        let other = GoalSampler::new(&model, &scene, 43).sample().unwrap();
        assert_ne!(other, goals[0]);
        // Independent check of every goal: limits, work area, clearance.
        let mut checker = CollisionChecker::new(&model, &scene);
        let mut data = Data::new(&model);
        for qa in &goals {
            let q = hanging_configuration(&model, qa);
            let (lo, hi) = model.limits.position_bounds(&q);
            assert!((0..7).all(|j| q[j] >= lo[j] && q[j] <= hi[j]), "{q:?} outside limits");
            forward_kinematics(&model, &mut data, &q);
            assert!(WORK_AREA.contains(&gripper_position(&model, &data)));
            let min = checker
                .signed_distances(&model, &mut data, &q)
                .iter()
                .map(|p| p.distance)
                .fold(f64::INFINITY, f64::min);
            assert!(min >= GOAL_CLEARANCE, "goal {qa:?} clearance {min}");
        }
    }
}

#[test]
fn goal_check_names_the_problem() {
    let model = Model::default_crane();
    let scene = Scenario::none().scene();
    let mut checker = CollisionChecker::new(&model, &scene);
    let mut data = Data::new(&model);
    // Boom low, jib down, telescope out: the grapple goes through the truck bed.
    let bad = ActuatedVector::from_column_slice(&[0.0, 0.0, -0.9, 2.2, 0.0]);
    match check_goal(&model, &mut checker, &mut data, &bad) {
        Err(e @ GoalError::InCollision { .. }) => assert!(e.to_string().contains("grapple"), "{e}"),
        other => panic!("expected a collision, got {other:?}"),
    }
    let outside = ActuatedVector::from_column_slice(&[0.0, 2.0, 0.0, 1.0, 0.0]);
    match check_goal(&model, &mut checker, &mut data, &outside) {
        Err(GoalError::OutOfLimits { joint: 2, .. }) => {}
        other => panic!("expected q2 out of limits, got {other:?}"),
    }
}

/// A (4.10)-style trajectory of constant acceleration `a` from rest at `q0`.
fn constant_acceleration(q0: JointVector, a: JointVector, dt: f64, n: usize) -> Trajectory {
    let q = (0..n).map(|k| q0 + a * (0.5 * (k as f64 * dt).powi(2))).collect();
    let qd = (0..n).map(|k| a * (k as f64 * dt)).collect();
    Trajectory { dt, q, qd, u: None }
}

#[test]
fn trajectory_sampling_is_exact_for_constant_acceleration() {
    let model = Model::default_crane();
    let q0 = model.start_configuration();
    let a = JointVector::from_column_slice(&[0.1, -0.05, 0.02, 0.3, 0.0, 0.0, 1.0]);
    let traj = constant_acceleration(q0, a, 0.1, 31);
    assert!((traj.duration() - 3.0).abs() < 1e-12);
    for t in [0.0, 0.037, 1.25, 2.999, 3.0] {
        let (q, qd) = traj.sample(t);
        assert!((q - (q0 + a * (0.5 * t * t))).norm() < 1e-12, "q at {t}");
        assert!((qd - a * t).norm() < 1e-12, "qd at {t}");
    }
    // Clamped outside [0, T].
    assert_eq!(traj.sample(-1.0).0, q0);
    assert_eq!(traj.sample(10.0).0, *traj.q.last().unwrap());
}

#[test]
fn validation_catches_a_collision_between_coarse_samples() {
    let model = Model::default_crane();
    let scene = Scenario::wall(3.0).scene();
    let mut checker = CollisionChecker::new(&model, &scene);
    let mut data = Data::new(&model);
    // Two collision-free poses on either side of the wall (y = 3.05..3.35 m), the grapple
    // low: a straight joint-space move in between sweeps the grapple through the wall.
    let near = ActuatedVector::from_column_slice(&[1.0, 0.3, -0.6, 0.6, 0.0]);
    let far = ActuatedVector::from_column_slice(&[1.0, 0.1, 0.9, 2.2, 0.0]);
    for qa in [&near, &far] {
        let q = hanging_configuration(&model, qa);
        assert!(checker.collision_free(&model, &mut data, &q), "endpoint {qa:?} must be free");
    }
    let (q0, q1) = (hanging_configuration(&model, &near), hanging_configuration(&model, &far));
    let dt = 5.0;
    let v = (q1 - q0) / dt;
    let coarse = Trajectory { dt, q: vec![q0, q1], qd: vec![v, v], u: None };
    let report = validate(&model, &mut checker, &coarse, &far);
    assert_eq!(report.points, MIN_VALIDATION_POINTS);
    assert!(!report.collision_free, "the sweep through the wall must be caught: {report:?}");
    assert!(report.min_clearance < 0.0);
    assert!(report.goal_error < 1e-9);
    assert!(report.max_velocity_ratio > 0.0 && report.max_acceleration_ratio == 0.0);

    // Holding still at the start: free, no motion, goal error = gripper distance.
    let start = model.start_configuration();
    let still = Trajectory { dt: 0.1, q: vec![start; 10], qd: vec![JointVector::zeros(); 10], u: None };
    let report = validate(&model, &mut checker, &still, &far);
    assert!(report.collision_free && report.min_clearance > 0.5);
    assert_eq!(report.max_velocity_ratio, 0.0);
    forward_kinematics(&model, &mut data, &start);
    let p0 = gripper_position(&model, &data);
    forward_kinematics(&model, &mut data, &q1);
    assert!((report.goal_error - (p0 - gripper_position(&model, &data)).norm()).abs() < 1e-9);
}

/// Cancelling from the progress callback stops both planners within a generation / step,
/// with `stop.kind = StopKind::Cancelled`; progress fractions rise within [0, 1].
#[test]
fn planners_report_progress_and_stop_when_cancelled() {
    use craneplan::planners::RunControl;
    use craneplan::planners::ilqr::{MpcSettings, plan_mpc_with};
    use craneplan::planners::vpsto::{VpstoSettings, plan_with};
    use std::sync::Mutex;
    use std::sync::atomic::{AtomicBool, Ordering};
    let model = craneplan::Model::default_crane();
    let scene = craneplan::scene::Scene::truck_only();
    let goal = craneplan::planners::goals::GoalSampler::new(&model, &scene, 3).sample().unwrap();
    let start = model.start_qa;

    let cancel = AtomicBool::new(false);
    let seen = Mutex::new(Vec::new());
    let progress = |f: f64| {
        seen.lock().unwrap().push(f);
        if f >= 0.2 {
            cancel.store(true, Ordering::Relaxed);
        }
    };
    let control = RunControl { cancel: Some(&cancel), progress: Some(&progress) };
    let checker = craneplan::collision::CollisionChecker::new(&model, &scene);
    let r = plan_with(&model, &checker, &start, &goal, &VpstoSettings::default(), &control);
    assert_eq!(r.stop.kind, StopKind::Cancelled, "{:?}", r.stop);
    // 20 % of the 200-generation budget (100 + 4 refinements × 25), plus the one running.
    assert!(r.iterations <= 42, "stopped late: {} generations", r.iterations);
    let f = seen.lock().unwrap().clone();
    assert!(f.windows(2).all(|w| w[1] >= w[0]) && f.iter().all(|v| (0.0..=1.0).contains(v)), "{f:?}");

    cancel.store(false, Ordering::Relaxed);
    seen.lock().unwrap().clear();
    let x0 = craneplan::dynamics::state_at_rest(&model.start_configuration());
    let r = plan_mpc_with(&model, &scene, &x0, &goal, &MpcSettings::default(), &control);
    assert_eq!(r.stop.kind, StopKind::Cancelled, "{:?}", r.stop);
    assert!(!r.success && r.steps > 0 && r.steps <= 31, "{} steps", r.steps);
    assert_eq!(r.trajectory.len(), r.steps + 1);
}
