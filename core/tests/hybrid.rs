//! The hybrid planners (a network's guess refined by its expert) and swing-aware VP-STO:
//! results are never worse than their validation says, the Refined/Fallback flag is
//! honest, a warm start from an exact solution converges at once.

use craneplan::collision::CollisionChecker;
use craneplan::dynamics::state_at_rest;
use craneplan::kinematics::hanging_configuration;
use craneplan::learning::dataset::{DatasetSpec, Expert, ScenarioKind};
use craneplan::model::{ActuatedVector, Model};
use craneplan::planners::RunControl;
use craneplan::planners::ilqr::mpc::{plan_mpc_warm, plan_mpc_with};
use craneplan::planners::validation::validate;
use craneplan::planners::vpsto;
use craneplan::planning::{
    HybridSource, NetworkChoice, PlanDetails, PlanOutcome, Planner, PlannerSettings, Problem, plan,
};
use craneplan::scene::Scenario;
use nalgebra::Vector3;

fn problems(model: &Model, kind: ScenarioKind, n: usize) -> Vec<Problem> {
    let spec = DatasetSpec::new(kind, Expert::Vpsto, n, 31);
    (0..n)
        .filter_map(|k| spec.problem(model, k))
        .filter_map(|s| Problem::new(model, s.scenario, None, s.goal).ok())
        .collect()
}

/// The flag a hybrid's details give and the verdicts recomputed from its trajectory.
fn check_honest(model: &Model, p: &Problem, o: &PlanOutcome) -> bool {
    let mut checker = CollisionChecker::new(model, &p.scenario.scene());
    let m = o.metrics(model, p, &mut checker);
    let swing_free = m.swing.as_ref().is_ok_and(|s| s.report.collision_free);
    let (validated, source) = match &o.details {
        PlanDetails::VpstoHybrid { validated, source, .. }
        | PlanDetails::OcHybrid { validated, source, .. } => (*validated, *source),
        d => panic!("not a hybrid: {d:?}"),
    };
    // A validation the planner reports is the returned trajectory's own.
    let fresh = validate(model, &mut checker, &o.trajectory, &p.goal_qa);
    if let Some(v) = o.validated {
        assert_eq!(v, fresh, "reported validation is the trajectory's");
    }
    if validated {
        assert!(m.validation.collision_free && swing_free, "{source:?} claims validated but collides: {m:?}");
    }
    validated
}

/// On a few problems per scenario the VP-STO hybrid returns a plan that passes the dense and
/// swing-aware validation, whenever it says so, and it says so wherever cold swing-aware
/// VP-STO succeeds on the same problem.
#[test]
fn vpsto_hybrid_results_pass_their_validation() {
    let m = Model::default_crane();
    let none = RunControl::default();
    for kind in [ScenarioKind::None, ScenarioKind::Wall, ScenarioKind::Trees] {
        for p in problems(&m, kind, 2) {
            let settings = PlannerSettings::seeded(3);
            let o = plan(&m, Planner::VpstoHybrid, &p, &settings, NetworkChoice::Shipped, &none).unwrap();
            let ok = check_honest(&m, &p, &o);
            if !ok {
                let mut cold = settings.clone();
                cold.vpsto.swing_aware = true;
                let c = plan(&m, Planner::Vpsto, &p, &cold, NetworkChoice::Shipped, &none).unwrap();
                let mut checker = CollisionChecker::new(&m, &p.scenario.scene());
                assert!(!c.metrics(&m, &p, &mut checker).collision_free(), "{kind:?}: cold expert succeeds");
            }
        }
    }
}

/// The iLQR hybrid likewise on the scenarios with a shipped control net's region (none, wall).
#[test]
fn oc_hybrid_results_pass_their_validation() {
    let m = Model::default_crane();
    let none = RunControl::default();
    for kind in [ScenarioKind::None, ScenarioKind::Wall] {
        for p in problems(&m, kind, 2) {
            let o =
                plan(&m, Planner::OcHybrid, &p, &PlannerSettings::seeded(3), NetworkChoice::Shipped, &none)
                    .unwrap();
            let ok = check_honest(&m, &p, &o);
            if let PlanDetails::OcHybrid { success, .. } = o.details {
                assert!(!ok || success, "validated without reaching the goal");
            }
        }
    }
}

/// A guess through the wall with no generations to shorten or repair it fails the
/// refinement's validation; the hybrid then says Fallback and returns the cold expert's valid plan.
#[test]
fn a_bad_guess_falls_back() {
    let m = Model::default_crane();
    let none = RunControl::default();
    let p =
        Problem::from_gripper_goal(&m, Scenario::wall(1.75), None, Vector3::new(2.5, 5.0, 1.0), 0.0).unwrap();
    let checker = CollisionChecker::new(&m, &p.scenario.scene());
    // Straight line in joint space, grapple low: through the stake wall / the wall.
    let via: Vec<ActuatedVector> =
        (1..=8).map(|i| p.start_qa + (p.goal_qa - p.start_qa) * (i as f64 / 9.0)).collect();
    let s = vpsto::VpstoSettings::default();
    let mut settings = PlannerSettings::seeded(3);
    settings.hybrid.refine.generations = 0;
    settings.hybrid.refine.repair_generations = 0;
    settings.hybrid.refine.sigma = 1e-9;
    let opts = vpsto::RefineOptions {
        sigma: 0.1,
        generations: 0,
        repair_generations: 0,
        swing_aware: true,
        ..Default::default()
    };
    let r = vpsto::refine_from(&m, &checker, &p.start_qa, &p.goal_qa, &via, &s, &opts, &none);
    assert_eq!(r.generations(), 0);
    assert_eq!(r.stage, vpsto::RefineStage::Failed);
    assert!(!r.collision_free, "the straight line collides");
    assert!(!validate(&m, &mut checker.clone(), &r.trajectory, &p.goal_qa).collision_free);

    let o = plan(&m, Planner::VpstoHybrid, &p, &settings, NetworkChoice::Shipped, &none).unwrap();
    let net = plan(&m, Planner::VpstoNet, &p, &settings, NetworkChoice::Shipped, &none).unwrap();
    let mut c = CollisionChecker::new(&m, &p.scenario.scene());
    let net_ok = net.metrics(&m, &p, &mut c).collision_free();
    let PlanDetails::VpstoHybrid { source, validated, fallback_iterations, generations, .. } = o.details
    else {
        panic!()
    };
    assert_eq!(generations, 0);
    // With no generations the result is the net's guess exactly when that guess is valid.
    assert_eq!(source == HybridSource::Refined, net_ok, "net guess valid: {net_ok}");
    assert_eq!(fallback_iterations.is_some(), !net_ok);
    if source == HybridSource::Refined {
        // The guess itself (through the whitening and back: equal up to rounding).
        assert_eq!(o.trajectory.len(), net.trajectory.len());
        assert!((o.trajectory.duration() - net.trajectory.duration()).abs() < 1e-6);
    }
    assert!(validated);
}

/// iLQR-MPC warm-started from its own applied controls: the first solve starts next to a
/// converged plan (the multipliers start afresh, so not at zero iterations), needs at most
/// half the cold solve's iterations and reaches the goal again.
#[test]
fn oc_warm_start_from_an_exact_solution_converges_immediately() {
    let m = Model::default_crane();
    let none = RunControl::default();
    let p = problems(&m, ScenarioKind::None, 1).remove(0);
    let scene = p.scenario.scene();
    let x0 = state_at_rest(&hanging_configuration(&m, &p.start_qa));
    let s = PlannerSettings::default().mpc;
    let cold = plan_mpc_with(&m, &scene, &x0, &p.goal_qa, &s, &none);
    assert!(cold.success);
    let us = cold.trajectory.u.clone().unwrap();
    let warm = plan_mpc_warm(&m, &scene, &x0, &p.goal_qa, &s, &us, &none);
    assert!(warm.success);
    assert!(!warm.used_lift_guess);
    assert!(
        2 * warm.initial_solve.iterations <= cold.initial_solve.iterations,
        "warm {} vs cold {} iterations",
        warm.initial_solve.iterations,
        cold.initial_solve.iterations
    );
}

/// Problem 12 of the measurement set (none, seed 424242): plain VP-STO's plan is
/// collision-free as planned but collides once the grapple swings; swing-aware VP-STO's
/// passes the swing-aware replay.
#[test]
fn swing_aware_vpsto_passes_where_plain_vpsto_fails() {
    let m = Model::default_crane();
    let none = RunControl::default();
    let mut spec = DatasetSpec::new(ScenarioKind::None, Expert::Vpsto, 100, 424_242);
    spec.per_layout = 10;
    let s = spec.problem(&m, 12).unwrap();
    let p = Problem::new(&m, s.scenario, None, s.goal).unwrap();
    let mut settings = PlannerSettings::seeded(spec.expert_seed(12));
    let mut checker = CollisionChecker::new(&m, &p.scenario.scene());
    let plain = plan(&m, Planner::Vpsto, &p, &settings, NetworkChoice::Shipped, &none).unwrap();
    let pm = plain.metrics(&m, &p, &mut checker);
    assert!(pm.validation.collision_free);
    assert!(!pm.swing.as_ref().unwrap().report.collision_free, "plain VP-STO collides swinging");
    settings.vpsto.swing_aware = true;
    let aware = plan(&m, Planner::Vpsto, &p, &settings, NetworkChoice::Shipped, &none).unwrap();
    let am = aware.metrics(&m, &p, &mut checker);
    assert!(am.validation.collision_free);
    assert!(am.swing.as_ref().unwrap().report.collision_free, "swing-aware VP-STO does not");
}

/// The collision verdicts the hybrids validate with are those of the full dense validation
/// and of the swing-aware replay, on plans that pass and plans that fail (net guesses in
/// the wall and trees scenarios, straight lines through the wall, VP-STO plans).
#[test]
fn collision_verdicts_agree_with_the_full_checks() {
    use craneplan::planners::swing::SwingReplay;
    use craneplan::planners::validation::collision_free_dense;
    let m = Model::default_crane();
    let none = RunControl::default();
    let (mut free, mut colliding, mut swing_colliding) = (0, 0, 0);
    let mut replay = SwingReplay::new(&m);
    for kind in [ScenarioKind::Wall, ScenarioKind::Trees, ScenarioKind::None] {
        for p in problems(&m, kind, 3) {
            let mut settings = PlannerSettings::seeded(5);
            settings.vpsto.max_iterations = 15;
            let mut trajs = vec![];
            for planner in [Planner::VpstoNet, Planner::Vpsto, Planner::OcNet] {
                if let Ok(o) = plan(&m, planner, &p, &settings, NetworkChoice::Shipped, &none) {
                    trajs.push(o.trajectory);
                }
            }
            let line: Vec<ActuatedVector> =
                (1..=8).map(|i| p.start_qa + (p.goal_qa - p.start_qa) * (i as f64 / 9.0)).collect();
            let checker = CollisionChecker::new(&m, &p.scenario.scene());
            let opts = vpsto::RefineOptions {
                sigma: 0.1,
                generations: 0,
                repair_generations: 0,
                swing_aware: false,
                ..Default::default()
            };
            let r = vpsto::refine_from(
                &m,
                &checker,
                &p.start_qa,
                &p.goal_qa,
                &line,
                &settings.vpsto,
                &opts,
                &none,
            );
            trajs.push(r.trajectory);
            for t in &trajs {
                let mut c = checker.clone();
                let v = validate(&m, &mut c, t, &p.goal_qa);
                assert_eq!(collision_free_dense(&m, &mut c, t), v.collision_free, "{kind:?}");
                let full = SwingReplay::new(&m)
                    .replay(&m, &mut c, t, &p.goal_qa)
                    .is_ok_and(|r| r.report.collision_free);
                assert_eq!(replay.collision_free(&m, &mut c, t), full, "{kind:?} swing");
                free += usize::from(v.collision_free);
                colliding += usize::from(!v.collision_free);
                swing_colliding += usize::from(v.collision_free && !full);
            }
        }
    }
    assert!(free > 0 && colliding > 0, "both verdicts seen: {free} free, {colliding} colliding");
    eprintln!("{free} free, {colliding} colliding, {swing_colliding} colliding only swinging");
}

/// An oc-hybrid plan obeys the planner's model: every sample follows from the previous one
/// by the discrete state equation (4.10) with the plan's controls, the controls stay within
/// the limits, and a plan that claims to be validated ends within the MPC's goal tolerance.
#[test]
fn oc_hybrid_plans_obey_the_model_and_end_at_the_goal() {
    use craneplan::dynamics::{join_state, step};
    use craneplan::model::Data;
    use craneplan::planners::ilqr::GoalCheck;
    let m = Model::default_crane();
    let none = RunControl::default();
    let mut data = Data::new(&m);
    for kind in [ScenarioKind::None, ScenarioKind::Wall] {
        for p in problems(&m, kind, 2) {
            let settings = PlannerSettings::seeded(3);
            let o = plan(&m, Planner::OcHybrid, &p, &settings, NetworkChoice::Shipped, &none).unwrap();
            let t = &o.trajectory;
            let us = t.u.as_ref().expect("controls");
            assert_eq!(us.len() + 1, t.len());
            let x0 = state_at_rest(&hanging_configuration(&m, &p.start_qa));
            assert_eq!(join_state(&t.q[0], &t.qd[0]), x0, "starts at rest at the start");
            for (k, u) in us.iter().enumerate() {
                for i in 0..5 {
                    assert!(u[i].abs() <= m.limits.acceleration[i] * (1.0 + 1e-12), "control within limits");
                }
                let next = step(&m, &mut data, &join_state(&t.q[k], &t.qd[k]), u);
                let err = (next - join_state(&t.q[k + 1], &t.qd[k + 1])).amax();
                assert!(err < 1e-9, "{kind:?} step {k}: off the model by {err}");
            }
            if let PlanDetails::OcHybrid { validated: true, .. } = o.details {
                let last = t.len() - 1;
                let d = GoalCheck::new(&m, &p.goal_qa).measure(
                    &m,
                    &mut data,
                    &join_state(&t.q[last], &t.qd[last]),
                );
                assert!(settings.mpc.tolerance.holds(&d), "{kind:?}: validated but {d:?}");
            }
        }
    }
}

/// The swing-aware replay of a trajectory that obeys the planner's model (an oc-hybrid plan:
/// the control net's rollout with a solved tail or the warm MPC; the control net's bare
/// rollout; the cold MPC's plan) reproduces the trajectory's own q5, q6 and their rates, so
/// the oc-hybrid validates those with the dense check of the trajectory itself and the
/// simulated settling alone: `collision_free_dense(traj) && settling_collision_free(traj)`
/// is `SwingReplay::collision_free(traj)`.
#[test]
fn the_replay_of_a_model_trajectory_is_the_trajectory() {
    use craneplan::learning::features::Policy;
    use craneplan::learning::policy::ControlPolicy;
    use craneplan::planners::swing::{PassiveModel, SwingReplay};
    use craneplan::planners::validation::collision_free_dense;
    use craneplan::planning::network_for;
    let m = Model::default_crane();
    let none = RunControl::default();
    for kind in [ScenarioKind::None, ScenarioKind::Wall] {
        for p in problems(&m, kind, 3) {
            let settings = PlannerSettings::seeded(3);
            let scene = p.scenario.scene();
            let x0 = state_at_rest(&hanging_configuration(&m, &p.start_qa));
            let hybrid = plan(&m, Planner::OcHybrid, &p, &settings, NetworkChoice::Shipped, &none).unwrap();
            let (net, _) =
                network_for(Policy::Control, &p.scenario.obstacles, NetworkChoice::Shipped).unwrap();
            let obstacles = p.scenario.obstacle_parameters();
            let rollout = ControlPolicy::new(net, obstacles.len())
                .unwrap()
                .rollout(&m, &x0, &p.goal_qa, &obstacles, settings.horizon())
                .unwrap()
                .trajectory;
            let cold = plan_mpc_with(&m, &scene, &x0, &p.goal_qa, &settings.mpc, &none).trajectory;
            for (what, t) in [("oc-hybrid", &hybrid.trajectory), ("rollout", &rollout), ("cold MPC", &cold)] {
                let mut replay = SwingReplay::new(&m);
                assert_eq!(replay.passive_model(&m, t), PassiveModel::Discrete);
                let swung = replay.swing(&m, t).unwrap();
                let err = swung
                    .q
                    .iter()
                    .zip(&t.q)
                    .chain(swung.qd.iter().zip(&t.qd))
                    .map(|(a, b)| (a - b).amax())
                    .fold(0.0, f64::max);
                assert!(err <= 1e-12, "{kind:?} {what}: the replay is off the trajectory by {err}");
                let mut c = CollisionChecker::new(&m, &scene);
                let fast =
                    collision_free_dense(&m, &mut c, t) && replay.settling_collision_free(&m, &mut c, t);
                assert_eq!(fast, SwingReplay::new(&m).collision_free(&m, &mut c, t), "{kind:?} {what}");
            }
        }
    }
}
