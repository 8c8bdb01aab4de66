//! AL-iLQR and its MPC driver: exact Jacobians vs finite differences, constraint gradients,
//! convergence, monotone inner loop, obstacle avoidance, MPC success.
//! Run: `cargo test -p craneplan --release --test ilqr`
use craneplan::planners::StopKind;

use craneplan::collision::CollisionChecker;
use craneplan::dynamics::{State, join_state, state_at_rest, step};
use craneplan::kinematics::{forward_kinematics, gripper_position, hanging_configuration};
use craneplan::model::{ActuatedVector, Data, JointVector, Model, NA};
use craneplan::planners::goals::GoalSampler;
use craneplan::planners::ilqr::constraints::{ConstraintSettings, Constraints};
use craneplan::planners::ilqr::guess::lift_swing_guess;
use craneplan::planners::ilqr::{
    AlIlqr, IlqrSettings, LinearizeScratch, MpcSettings, SolveReport, linearize, plan_mpc,
};
use craneplan::planners::validation::validate;
use craneplan::scene::{Obstacles, Scene};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_state(model: &Model, rng: &mut ChaCha8Rng) -> (State, ActuatedVector) {
    let l = &model.limits;
    let mut q = JointVector::from_fn(|i, _| rng.random_range(l.position_lower[i]..l.position_upper[i]));
    q[4] += craneplan::model::Limits::q5_hanging(q[1], q[2]);
    let qd = JointVector::from_fn(|i, _| rng.random_range(-1.0..1.0) * l.velocity[i]);
    let u = ActuatedVector::from_fn(|i, _| rng.random_range(-1.0..1.0) * l.acceleration[i]);
    (join_state(&q, &qd), u)
}

#[test]
fn linearization_matches_central_differences() {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    let mut dual = LinearizeScratch::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let h = 1e-6;
    for _ in 0..10 {
        let (x, u) = random_state(&model, &mut rng);
        let (next, a, b) = linearize(&model, &mut dual, &x, &u);
        assert!((next - step(&model, &mut data, &x, &u)).amax() < 1e-12);
        for j in 0..14 {
            let mut e = State::zeros();
            e[j] = h;
            let fd =
                (step(&model, &mut data, &(x + e), &u) - step(&model, &mut data, &(x - e), &u)) / (2.0 * h);
            let err = (fd - a.column(j)).amax();
            assert!(err < 1e-6 * (1.0 + fd.amax()), "A column {j}: error {err}");
        }
        for j in 0..NA {
            let mut e = ActuatedVector::zeros();
            e[j] = h;
            let fd =
                (step(&model, &mut data, &x, &(u + e)) - step(&model, &mut data, &x, &(u - e))) / (2.0 * h);
            let err = (fd - b.column(j)).amax();
            assert!(err < 1e-6 * (1.0 + fd.amax()), "B column {j}: error {err}");
        }
    }
}

#[test]
fn constraint_gradients_match_central_differences() {
    let model = Model::default_crane();
    let scene = Scene::new(&Obstacles::Wall { height: 1.5 });
    let mut c = Constraints::new(&model, &scene, ConstraintSettings::default());
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let h = 1e-6;
    let (mut rows, mut plus, mut minus) = (Vec::new(), Vec::new(), Vec::new());
    let mut checked = 0;
    // Nonzero multipliers: every collision row is evaluated exactly (no culling).
    let exact = vec![1.0; c.num_state() + Constraints::num_control()];
    for _ in 0..20 {
        let (x, u) = random_state(&model, &mut rng);
        c.stage(&model, 1, 80, &x, &u, true, &exact, &mut rows);
        assert_eq!(rows.len(), c.num_state() + Constraints::num_control());
        for j in 0..19 {
            let (mut xp, mut xm, mut up, mut um) = (x, x, u, u);
            if j < 14 {
                xp[j] += h;
                xm[j] -= h;
            } else {
                up[j - 14] += h;
                um[j - 14] -= h;
            }
            c.stage(&model, 1, 80, &xp, &up, false, &exact, &mut plus);
            c.stage(&model, 1, 80, &xm, &um, false, &exact, &mut minus);
            for (i, r) in rows.iter().enumerate() {
                let fd = (plus[i].value - minus[i].value) / (2.0 * h);
                let an: f64 = r.entries().filter(|&(p, _)| p == j).map(|(_, v)| v).sum();
                // Collision rows are only differentiable away from contact switches.
                let tol = if i < c.num_collision() { 1e-3 } else { 1e-7 };
                if i < c.num_collision() && (plus[i].value - minus[i].value).abs() > 1e-3 {
                    continue;
                }
                assert!((fd - an).abs() < tol * (1.0 + fd.abs()), "row {i} dir {j}: fd {fd} analytic {an}");
                checked += 1;
            }
        }
    }
    assert!(checked > 10_000);
    // Stage 0 has no state rows, the terminal stage no control rows.
    let (x, u) = random_state(&model, &mut rng);
    c.stage(&model, 0, 80, &x, &u, true, &[], &mut rows);
    assert_eq!(rows.len(), Constraints::num_control());
    c.stage(&model, 80, 80, &x, &u, true, &[], &mut rows);
    assert_eq!(rows.len(), c.num_state());
}

/// Rows with zero multipliers whose pair is farther apart than the margin are culled
/// (bounding-box test instead of GJK), and zero-multiplier rows that are inactive by their
/// exact distance get no gradient: both must be inactive rows, with a value that bounds the
/// exact one from above and stays negative.
#[test]
fn culled_collision_rows_are_inactive_upper_bounds() {
    let model = Model::default_crane();
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let (mut culled_rows, mut exact_rows) = (Vec::new(), Vec::new());
    for obstacles in
        [Obstacles::Wall { height: 2.0 }, Obstacles::Trees { positions: vec![[1.5, 4.0], [4.0, 5.5]] }]
    {
        let scene = Scene::new(&obstacles);
        let mut c = Constraints::new(&model, &scene, ConstraintSettings::default());
        let exact = vec![1.0; c.num_state() + Constraints::num_control()];
        let (mut culled, mut kept) = (0, 0);
        for _ in 0..200 {
            let (x, u) = random_state(&model, &mut rng);
            c.stage(&model, 1, 80, &x, &u, true, &[], &mut culled_rows);
            c.stage(&model, 1, 80, &x, &u, true, &exact, &mut exact_rows);
            for i in 0..c.num_collision() {
                let (a, e) = (&culled_rows[i], &exact_rows[i]);
                if a.len == 0 {
                    culled += 1;
                    assert!(
                        e.value < 0.0 && a.value < 0.0,
                        "culled row {i} is active: {} / {}",
                        a.value,
                        e.value
                    );
                    assert!(a.value >= e.value - 1e-12, "culled value {} below exact {}", a.value, e.value);
                } else {
                    kept += 1;
                    assert_eq!(a, e, "kept row {i} differs");
                }
            }
            for i in c.num_collision()..exact_rows.len() {
                assert_eq!(culled_rows[i], exact_rows[i]);
            }
        }
        assert!(culled > 0 && kept > 0, "culled {culled}, kept {kept}");
    }
}

/// The line search's values-only rows and the rows that reuse the kinematics the dynamics
/// left in `data` are bit for bit those of [`Constraints::stage`], culled or exact.
#[test]
fn reused_kinematics_and_values_only_rows_are_the_same_bits() {
    let model = Model::default_crane();
    let scene = Scene::new(&Obstacles::Wall { height: 1.5 });
    let mut c = Constraints::new(&model, &scene, ConstraintSettings::default());
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let mut data = Data::new(&model);
    let (mut plain, mut reused, mut values) = (Vec::new(), Vec::new(), Vec::new());
    let exact = vec![1.0; c.num_state() + Constraints::num_control()];
    for t in 0..40 {
        let (x, u) = random_state(&model, &mut rng);
        let lambda: &[f64] = if t % 2 == 0 { &exact } else { &[] };
        for jacobian in [true, false] {
            c.stage(&model, 1, 80, &x, &u, jacobian, lambda, &mut plain);
            // The rollout step runs the kinematics of x's configuration on `data`.
            step(&model, &mut data, &x, &u);
            c.stage_with_fk(&model, Some(&data), 1, 80, &x, &u, jacobian, lambda, &mut reused);
            assert_eq!(plain.len(), reused.len());
            for (a, b) in plain.iter().zip(&reused) {
                assert_eq!(a.value.to_bits(), b.value.to_bits());
                assert_eq!(a.len, b.len);
                for k in 0..a.len {
                    assert_eq!(a.index[k], b.index[k]);
                    assert_eq!(a.coef[k].to_bits(), b.coef[k].to_bits());
                }
            }
            c.stage_values(&model, Some(&data), 1, 80, &x, &u, lambda, &mut values);
            assert!(plain.iter().zip(&values).all(|(a, v)| a.value.to_bits() == v.to_bits()));
            assert_eq!(plain.len(), values.len());
        }
    }
}

/// The truck's boxes get `truck_margin`, every other obstacle `collision_margin`: each
/// collision row is `margin − d` with `d` the checker's own signed distance of the pair.
#[test]
fn truck_pairs_use_the_truck_margin() {
    let model = Model::default_crane();
    let scene = Scene::new(&Obstacles::Wall { height: 2.0 });
    let settings =
        ConstraintSettings { truck_margin: 0.15, midpoint_rows: false, ..ConstraintSettings::default() };
    let mut c = Constraints::new(&model, &scene, settings);
    let exact = vec![1.0; c.num_state() + Constraints::num_control()];
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut rows = Vec::new();
    let (mut truck, mut other) = (0, 0);
    for _ in 0..20 {
        let (x, u) = random_state(&model, &mut rng);
        c.stage(&model, 1, 80, &x, &u, false, &exact, &mut rows);
        let q = JointVector::from_fn(|j, _| x[j]);
        let mut checker = CollisionChecker::new(&model, &scene);
        let d = checker.signed_distances(&model, &mut Data::new(&model), &q);
        assert_eq!(d.len(), c.num_collision());
        for (row, p) in rows.iter().zip(&d) {
            let is_truck = scene.obstacles[p.obstacle].kind == craneplan::scene::ObstacleKind::Truck;
            let margin = if is_truck { 0.15 } else { 0.04 };
            assert!(
                (row.value - (margin - p.distance)).abs() < 1e-9,
                "{} vs {}",
                row.value,
                margin - p.distance
            );
            if is_truck { truck += 1 } else { other += 1 }
        }
    }
    assert!(truck > 0 && other > 0, "truck rows {truck}, other rows {other}");
}

fn check_monotone(r: &SolveReport) {
    for costs in &r.inner_costs {
        for w in costs.windows(2) {
            assert!(w[1] < w[0], "inner AL cost increased: {} -> {}", w[0], w[1]);
        }
    }
}

fn start_state(model: &Model) -> State {
    state_at_rest(&craneplan::kinematics::start_configuration(model))
}

#[test]
fn converges_without_obstacles_and_cost_decreases_monotonically() {
    let model = Model::default_crane();
    let scene = Scene::truck_only();
    let mut goals = GoalSampler::new(&model, &scene, 11);
    for _ in 0..3 {
        let goal = goals.sample().unwrap();
        let mut s = AlIlqr::new(&model, &scene, &goal, IlqrSettings::default());
        s.initialize(&start_state(&model), vec![ActuatedVector::zeros(); 80]);
        let t = std::time::Instant::now();
        let mut r = s.solve();
        check_monotone(&r);
        if r.stop.kind != StopKind::Converged || (s.xs[80] - s.goal()).fixed_rows::<7>(0).amax() > 0.05 {
            // The direct path is blocked by the stake wall: start from the lift guess.
            s.initialize(&start_state(&model), lift_swing_guess(&model, &start_state(&model), &goal, 80));
            r = s.solve();
        }
        eprintln!(
            "goal {goal:?}: {:?} {} iters {} outer, cost {:.4}, viol {:.2e}, {:.3} s",
            r.stop.kind.key(),
            r.iterations,
            r.outer_iterations,
            r.cost,
            r.max_violation,
            t.elapsed().as_secs_f64()
        );
        assert_eq!(r.stop.kind, StopKind::Converged, "{:?} worst {:?}", r.stop, s.worst_constraint());
        assert!(r.max_violation <= 1e-3);
        check_monotone(&r);
        let end = s.xs.last().unwrap();
        assert!((end - s.goal()).fixed_rows::<7>(0).amax() < 0.05, "end {end:?}");
    }
}

/// A goal low behind the wall (h = 1.5 m): the gripper must pass over it.
fn goal_behind_wall(model: &Model, scene: &Scene) -> ActuatedVector {
    let mut goals = GoalSampler::new(model, scene, 21);
    let mut data = Data::new(model);
    loop {
        let g = goals.sample().unwrap();
        forward_kinematics(model, &mut data, &hanging_configuration(model, &g));
        let p = gripper_position(model, &data);
        if p.y > 4.0 && p.x > 0.5 && p.x < 5.0 && p.z < 1.2 {
            return g;
        }
    }
}

#[test]
fn mpc_reaches_goal_behind_the_wall_without_collision() {
    let model = Model::default_crane();
    let scene = Scene::new(&Obstacles::Wall { height: 1.5 });
    let goal = goal_behind_wall(&model, &scene);
    let r = plan_mpc(&model, &scene, &goal, &MpcSettings::default());
    let mut checker = CollisionChecker::new(&model, &scene);
    let v = validate(&model, &mut checker, &r.trajectory, &goal);
    eprintln!(
        "goal {goal:?}: {:?} steps {} {:.3} s gripper {:.4} m, validation {v:?}",
        r.stop, r.steps, r.compute_time_s, r.gripper_error
    );
    assert!(r.success, "{:?}", r.stop);
    assert!(r.gripper_error <= 0.05);
    let traj = &r.trajectory;
    assert_eq!(traj.u.as_ref().unwrap().len() + 1, traj.len());
    // Wall: its obstacle index is the last one; the crane never comes within it.
    let wall = scene.obstacle_id("wall").unwrap();
    let mut data = Data::new(&model);
    for q in &traj.q {
        let d = checker.signed_distances(&model, &mut data, q);
        for p in d.iter().filter(|p| p.obstacle == wall) {
            assert!(p.distance > 0.0, "wall penetrated: {p:?}");
        }
    }
    assert!(v.max_velocity_ratio <= 1.0 && v.max_acceleration_ratio <= 1.0 + 1e-12, "{v:?}");
    assert_eq!(v.max_position_violation, 0.0);
}

/// The crane, a 1.5 m wall, a sampled goal behind it and the start state: the problem of the
/// warm-start and shift tests.
fn wall_problem() -> (Model, Scene, ActuatedVector, State) {
    let model = Model::default_crane();
    let scene = Scene::new(&Obstacles::Wall { height: 1.5 });
    let goal = GoalSampler::new(&model, &scene, 3).sample().unwrap();
    let x0 = start_state(&model);
    (model, scene, goal, x0)
}

/// After a shift to exactly the predicted state the solver's states are the rollout of the
/// shifted controls (the reuse of the old rollout is exact), and the profile counts the
/// solve's iterations.
#[test]
fn shift_to_the_prediction_equals_a_fresh_rollout() {
    let (model, scene, goal, x0) = wall_problem();
    let mut s = AlIlqr::new(&model, &scene, &goal, IlqrSettings::default());
    s.initialize(&x0, lift_swing_guess(&model, &x0, &goal, 80));
    let r = s.solve_with(4, 2);
    assert_eq!(s.profile.iterations, r.iterations);
    assert!(s.profile.linearizations >= 1 && s.profile.linearize_s > 0.0);
    for _ in 0..3 {
        let x1 = s.xs[1];
        s.shift(&x1);
        let mut data = Data::new(&model);
        let fresh = craneplan::planners::ilqr::al_ilqr::rollout(&model, &mut data, &x1, &s.us);
        assert_eq!(s.xs, fresh);
        assert_eq!(s.us[79], ActuatedVector::zeros());
    }
}

/// A deferred shift followed by a solve gives the iterates of the incremental shift
/// (relinearisation of the new stages only) bit for bit.
#[test]
fn deferred_shift_then_solve_equals_incremental_shift() {
    let (model, scene, goal, x0) = wall_problem();
    let mut a = AlIlqr::new(&model, &scene, &goal, IlqrSettings::default());
    a.initialize(&x0, lift_swing_guess(&model, &x0, &goal, 80));
    a.solve_with(6, 2);
    let mut b = AlIlqr::new(&model, &scene, &goal, IlqrSettings::default());
    b.initialize(&x0, lift_swing_guess(&model, &x0, &goal, 80));
    b.solve_with(6, 2);
    for _ in 0..3 {
        let x1 = a.xs[1];
        a.shift(&x1);
        b.shift_deferred(&x1);
        assert_eq!(a.xs, b.xs);
    }
    let (ra, rb) = (a.solve_with(2, 1), b.solve_with(2, 1));
    assert_eq!(ra.cost.to_bits(), rb.cost.to_bits());
    assert_eq!(ra.max_violation.to_bits(), rb.max_violation.to_bits());
    assert_eq!(a.xs, b.xs);
    assert_eq!(a.us, b.us);
}

/// `solve_until` stops at the first iterate its predicate accepts: that iterate is the one
/// `solve_with` reaches with as many iterations, the violation it reports (computed in the
/// line search, the relinearisation left out) is that of the relinearised iterate, and a
/// solve continued from there is the uninterrupted one.
#[test]
fn solve_until_stops_at_the_first_good_enough_iterate() {
    let (model, scene, goal, x0) = wall_problem();
    let guess = lift_swing_guess(&model, &x0, &goal, 80);
    let fresh = || {
        let mut s = AlIlqr::new(&model, &scene, &goal, IlqrSettings::default());
        s.initialize(&x0, guess.clone());
        s
    };
    // A predicate that holds at once: no iteration.
    let mut a = fresh();
    let r = a.solve_until(150, 12, |xs, _| xs.len() == 81);
    assert_eq!((r.stop.kind, r.iterations), (StopKind::GoalReached, 0));
    assert_eq!(a.us, guess);
    // Good enough on its 4th question (the start and three accepted iterates).
    let (mut a, mut b) = (fresh(), fresh());
    let (mut asked, mut seen) = (0, Vec::new());
    let r = a.solve_until(150, 12, |xs, v| {
        asked += 1;
        seen.push((xs.to_vec(), v));
        asked == 4
    });
    assert_eq!(r.stop.kind, StopKind::GoalReached, "{:?}", r.stop);
    assert_eq!(asked, 4);
    let rb = b.solve_with(r.iterations, 12);
    assert_eq!(rb.iterations, r.iterations);
    assert_eq!(a.xs, b.xs);
    assert_eq!(a.us, b.us);
    let (last_xs, last_v) = seen.pop().unwrap();
    assert_eq!(last_xs, a.xs, "the predicate saw the accepted iterate");
    assert_eq!(last_v.to_bits(), b.max_violation().to_bits());
    assert_eq!(r.max_violation.to_bits(), b.max_violation().to_bits());
    assert_eq!(a.max_violation().to_bits(), b.max_violation().to_bits());
    a.ensure_linearized();
    assert_eq!(a.max_violation().to_bits(), b.max_violation().to_bits());
    assert!(seen.iter().all(|(_, v)| v.is_finite() && *v >= 0.0));
    // Continued, both give the same iterates.
    let (ra, rb) = (a.solve_with(5, 3), b.solve_with(5, 3));
    assert_eq!(ra.cost.to_bits(), rb.cost.to_bits());
    assert_eq!(a.xs, b.xs);
    assert_eq!(a.us, b.us);
}

/// `GoalCheck::reached` (joint tolerances first) agrees with `GoalTolerance::holds` of
/// the full measure, on states around the goal.
#[test]
fn goal_check_shortcut_agrees_with_the_full_measure() {
    use craneplan::planners::ilqr::{GoalCheck, GoalTolerance};
    let model = Model::default_crane();
    let goal = GoalSampler::new(&model, &Scene::truck_only(), 4).sample().unwrap();
    let check = GoalCheck::new(&model, &goal);
    let tol = GoalTolerance::default();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut data = Data::new(&model);
    let (mut yes, mut no) = (0, 0);
    for _ in 0..400 {
        let scale = [0.002, 0.01, 0.05][rng.random_range(0..3)];
        let q = check.goal_q + JointVector::from_fn(|_, _| rng.random_range(-1.0..1.0) * scale);
        let qd = JointVector::from_fn(|_, _| rng.random_range(-1.0..1.0) * scale);
        let x = join_state(&q, &qd);
        let want = tol.holds(&check.measure(&model, &mut data, &x));
        assert_eq!(check.reached(&model, &mut data, &x, &tol), want, "x {x:?}");
        if want { yes += 1 } else { no += 1 }
    }
    assert!(yes > 10 && no > 10, "reached {yes}, not {no}");
}
