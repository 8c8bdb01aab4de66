//! Swing-aware replay (`planners::swing`) against independent truths: the linearised
//! compound pendulum under a constant suspension acceleration (built from the model's
//! inertial parameters and forward kinematics, not from the dynamics code), the
//! iLQR-MPC's own swinging trajectory, a crane at rest, the grapple-axis geometry, and a
//! VP-STO plan (convergence in the sub-step count, timing).

use craneplan::collision::CollisionChecker;
use craneplan::kinematics::{forward_kinematics, frame_placement, hanging_equilibrium};
use craneplan::model::{ACTUATED, ActuatedVector, Data, JointVector, Model, NON_ACTUATED, assemble};
use craneplan::planners::Trajectory;
use craneplan::planners::goals::GoalSampler;
use craneplan::planners::ilqr::{MpcSettings, plan_mpc};
use craneplan::planners::swing::{PassiveModel, SwingReplay, SwingSettings, swing_angle};
use craneplan::planners::vpsto::{VpstoSettings, plan};
use craneplan::scene::Scenario;
use craneplan::trajectory::HangingOffset;
use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::{FRAC_PI_2, PI};

/// Actuated joints held at `qa` except q4, which accelerates at `a4` from rest; `n`
/// samples every `dt`. Passive joints at the plumb value (the replay ignores them).
fn telescope_push(qa: &ActuatedVector, a4: f64, dt: f64, n: usize) -> Trajectory {
    let (mut q, mut qd) = (Vec::new(), Vec::new());
    for k in 0..n {
        let t = k as f64 * dt;
        let mut a = *qa;
        a[3] += 0.5 * a4 * t * t;
        q.push(assemble(&a, FRAC_PI_2 - a[1] - a[2], FRAC_PI_2));
        let v = ActuatedVector::new(0.0, 0.0, 0.0, a4 * t, 0.0);
        qd.push(assemble(&v, 0.0, 0.0));
    }
    Trajectory { dt, q, qd, u: None }
}

/// (a) A constant telescope acceleration translates the q5 joint with a constant
/// acceleration `a_s`. In the frame moving with it the pendulum (bodies moved by q5, mass
/// M, centre of mass `ρ` from the q5 axis `e`, inertia I about the axis) feels the gravity
/// `g − a_s`; linearised about the rest equilibrium,
/// `I θ̈ + c θ̇ + k θ = τ₀` with `τ₀ = M (ρ × (−a_s))·e`, `k = −M ((e × ρ) × (g − a_s))·e`:
/// a damped oscillator about the static deflection `θ_s = τ₀/k` (≈ a/g), period
/// `2π/ω_d`, `ω₀ = √(k/I)`, `ζ = c / (2√(kI))`, from rest at θ = 0. The replay's q5 must
/// follow that curve.
#[test]
fn constant_telescope_acceleration_matches_the_linearised_pendulum() {
    let model = Model::default_crane();
    let qa = model.start_qa;
    let eq = hanging_equilibrium(&model, &qa);
    let q_eq = assemble(&qa, eq.q5, eq.q6);
    let mut data = Data::new(&model);
    forward_kinematics(&model, &mut data, &q_eq);
    let i5 = NON_ACTUATED[0];
    let b5 = model.bodies.iter().position(|b| b.coord == i5).unwrap();
    let axis = data.world_m_body[b5].rot * model.bodies[b5].axis;
    let pivot = data.world_m_body[b5].trans;
    // Suspension acceleration per unit q̈4, by a finite difference of the pivot (exactly
    // linear in q4 since only prismatic joints move).
    let mut q_h = q_eq;
    q_h[ACTUATED[3]] += 1e-3;
    forward_kinematics(&model, &mut data, &q_h);
    let dpivot = (data.world_m_body[b5].trans - pivot) / 1e-3;
    forward_kinematics(&model, &mut data, &q_eq);

    for a4 in [0.05, 0.5] {
        let a_s = dpivot * a4;
        let g_e = model.gravity - a_s;
        let (mut mass, mut moment, mut inertia) = (0.0, Vector3::zeros(), 0.0);
        for b in model.bodies_moved_by(i5) {
            let body = &model.bodies[b];
            let m = body.inertia.mass;
            let placement = &data.world_m_body[b];
            let r = placement.transform_point(&body.inertia.com) - pivot;
            let rot: Matrix3<f64> = placement.rot * body.inertia.rot_inertia * placement.rot.transpose();
            inertia += axis.dot(&(rot * axis)) + m * axis.cross(&r).norm_squared();
            mass += m;
            moment += r * m;
        }
        let rho = moment / mass;
        let tau0 = mass * rho.cross(&(-a_s)).dot(&axis);
        let k = -mass * axis.cross(&rho).cross(&g_e).dot(&axis);
        let c = model.viscous_friction[i5];
        let theta_s = tau0 / k;
        let w0 = (k / inertia).sqrt();
        let zeta = c / (2.0 * (k * inertia).sqrt());
        let wd = w0 * (1.0 - zeta * zeta).sqrt();
        println!(
            "q̈4 = {a4} m/s²: M = {mass:.2} kg, d = {:.3} m, I = {inertia:.2} kg m², θ_s = {theta_s:.5} rad, period 2π/ω_d = {:.3} s (2π√(I/(M g d)) = {:.3} s), ζ = {zeta:.4}",
            rho.norm(),
            2.0 * PI / wd,
            2.0 * PI * (inertia / (mass * 9.81 * rho.norm())).sqrt()
        );
        let expected = |t: f64| {
            theta_s
                * (1.0
                    - (-zeta * w0 * t).exp()
                        * ((wd * t).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * t).sin()))
        };
        // Deviation of a replayed push from the theory: q5 and q6, relative to θ_s.
        let deviation = |swung: &Trajectory, plan: &Trajectory| {
            let (mut worst, mut worst_q6): (f64, f64) = (0.0, 0.0);
            for (k, q) in swung.q.iter().enumerate() {
                let t = k as f64 * swung.dt;
                worst = worst.max((q[i5] - eq.q5 - expected(t)).abs());
                worst_q6 = worst_q6.max((q[NON_ACTUATED[1]] - eq.q6).abs());
                for &j in &ACTUATED {
                    assert_eq!(q[j], plan.q[k][j], "the actuated joints are the plan's");
                }
            }
            (worst / theta_s.abs(), worst_q6 / theta_s.abs())
        };

        let traj = telescope_push(&qa, a4, 0.02, 401);
        let mut replay = SwingReplay::new(&model);
        let (rel, rel_q6) = deviation(&replay.swing(&model, &traj).unwrap(), &traj);
        // The discrete model (4.10) at Ts on the same push, for comparison.
        let mut coarse = telescope_push(&qa, a4, model.sampling_time, 81);
        coarse.u = Some(vec![ActuatedVector::new(0.0, 0.0, 0.0, a4, 0.0); 80]);
        let mut discrete = SwingReplay::with_settings(
            &model,
            SwingSettings { model: Some(PassiveModel::Discrete), ..Default::default() },
        );
        let (rel_discrete, _) = deviation(&discrete.swing(&model, &coarse).unwrap(), &coarse);
        println!(
            "  continuous replay: max |q5 − theory| = {rel:.2e} of θ_s, max |δq6| = {rel_q6:.1e} of θ_s; discrete (4.10) at Ts: {rel_discrete:.2e} of θ_s"
        );
        assert!(theta_s.abs() > 1e-3, "the push deflects the grapple ({theta_s})");
        assert!(rel < 0.01, "replay departs from the linear pendulum by {rel} of θ_s");
        assert!(rel_q6 < 0.01, "an in-plane push barely moves q6 ({rel_q6} of θ_s)");
        assert!(rel < rel_discrete, "fine integration is closer to the theory than (4.10) at Ts");
    }
}

/// The grapple axis (DH frame 8's z) of forward kinematics: its angle from the axis at the
/// hanging value is what `swing_angle` computes, and it points down at plumb.
#[test]
fn swing_angle_is_the_angle_of_the_grapple_axis() {
    let model = Model::default_crane();
    let hanging = HangingOffset::new(&model);
    let mut data = Data::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let axis_at = |data: &mut Data, q: &JointVector| {
        forward_kinematics(&model, data, q);
        frame_placement(&model, data, model.dh_frames[8]).rot.column(2).into_owned()
    };
    for _ in 0..200 {
        let qa = model.limits.sample_actuated(&mut rng);
        let plumb = assemble(&qa, FRAC_PI_2 - qa[1] - qa[2], FRAC_PI_2);
        let down = axis_at(&mut data, &plumb);
        assert!((down - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-9, "plumb axis {down:?}");
        let q_eq = hanging.configuration(&qa);
        let mut q = q_eq;
        q[NON_ACTUATED[0]] += rng.random_range(-1.2..1.2);
        q[NON_ACTUATED[1]] += rng.random_range(-0.7..0.7);
        let (a, b) = (axis_at(&mut data, &q), axis_at(&mut data, &q_eq));
        let truth = a.cross(&b).norm().atan2(a.dot(&b));
        let got = swing_angle(&q, hanging.offset(qa[4]));
        assert!((got - truth).abs() < 1e-9, "swing angle {got} vs axis angle {truth}");
    }
}

/// (b) An iLQR-MPC trajectory is dynamic already: replayed, it gives back its own q5, q6.
#[test]
fn ilqr_trajectory_is_reproduced() {
    let model = Model::default_crane();
    let scene = Scenario::none().scene();
    let goal = GoalSampler::new(&model, &scene, 11).sample().unwrap();
    let report = plan_mpc(&model, &scene, &goal, &MpcSettings::default());
    let traj = &report.trajectory;
    assert!(traj.u.is_some() && traj.len() > 10);
    let mut checker = CollisionChecker::new(&model, &scene);
    let mut replay = SwingReplay::new(&model);
    let r = replay.replay(&model, &mut checker, traj, &goal).unwrap();
    assert_eq!(r.report.model, PassiveModel::Discrete);
    let mut worst: f64 = 0.0;
    for (a, b) in r.trajectory.q.iter().zip(&traj.q).chain(r.trajectory.qd.iter().zip(&traj.qd)) {
        worst = worst.max((a - b).amax());
    }
    println!("iLQR ({} steps): max |Δ| over q, q̇ = {worst:.2e}; report {:?}", traj.len() - 1, r.report);
    assert!(worst < 1e-9, "replay departs from the iLQR trajectory by {worst}");
    let plain = craneplan::planners::validation::validate(&model, &mut checker, traj, &goal);
    assert_eq!(r.report.validation.collision_free, plain.collision_free);
    assert!((r.report.validation.min_clearance - plain.min_clearance).abs() < 1e-9);
    assert!(
        (r.report.final_energy - report.energy).abs() < 1e-9,
        "{} vs {}",
        r.report.final_energy,
        report.energy
    );

    // The continuous-time model differs from (4.10) at Ts = 0.1 s only by the
    // discretisation: the swing stays close.
    let mut cont = SwingReplay::with_settings(
        &model,
        SwingSettings { model: Some(PassiveModel::Continuous), ..Default::default() },
    );
    let c = cont.swing(&model, traj).unwrap();
    let dev = c.q.iter().zip(&traj.q).map(|(a, b)| (a - b).amax()).fold(0.0, f64::max);
    println!(
        "continuous-time replay of the iLQR plan: max |Δq| = {dev:.3e} rad from (4.10) (max swing {:.3} rad)",
        r.report.max_swing_rad
    );
    // Same motion, different discretisation of the swing: close, not equal.
    assert!(dev > 1e-6 && dev < r.report.max_swing_rad, "continuous and discrete swing differ by {dev} rad");
}

/// (c) A crane at rest, grapple in equilibrium, stays at rest.
#[test]
fn rest_stays_at_rest() {
    let model = Model::default_crane();
    let q0 = craneplan::kinematics::start_configuration(&model);
    let scene = Scenario::none().scene();
    let mut checker = CollisionChecker::new(&model, &scene);
    for (dt, u) in [(0.02, None), (model.sampling_time, Some(vec![ActuatedVector::zeros(); 49]))] {
        let traj = Trajectory { dt, q: vec![q0; 50], qd: vec![JointVector::zeros(); 50], u };
        let mut replay = SwingReplay::new(&model);
        let r = replay.replay(&model, &mut checker, &traj, &model.start_qa).unwrap();
        for q in r.trajectory.q.iter().chain(&r.settling.q) {
            assert!((q - q0).amax() < 1e-9, "{q:?} moved from {q0:?}");
        }
        assert!(r.report.final_energy.abs() < 1e-9, "energy {}", r.report.final_energy);
        assert_eq!(r.report.settle_time_s, Some(0.0));
        assert!(r.report.max_swing_rad < 1e-9, "swing {}", r.report.max_swing_rad);
        assert!(r.report.collision_free);
        assert_eq!(r.settling.len(), 1);
    }
}

/// (d) A VP-STO plan: the grapple swings, the report is finite, the grapple settles; the
/// default sub-step count is converged; and the replay's cost.
#[test]
fn vpsto_plan_swings_and_settles() {
    let model = Model::default_crane();
    let scene = Scenario::wall(2.0).scene();
    let checker = CollisionChecker::new(&model, &scene);
    // A typical plan of about 5 s (the first of these goals whose plan lasts 4.5 s or more).
    let mut sampler = GoalSampler::new(&model, &scene, 3);
    let (goal, res) = (0..8)
        .map(|_| {
            let goal = sampler.sample().unwrap();
            (goal, plan(&model, &checker, &model.start_qa, &goal, &VpstoSettings::default()))
        })
        .find(|(_, r)| r.trajectory.duration() >= 4.5)
        .expect("a plan of 4.5 s or more among 8 goals");
    let traj = &res.trajectory;
    let mut checker = checker;
    let mut replay = SwingReplay::new(&model);
    let r = replay.replay(&model, &mut checker, traj, &goal).unwrap();
    let rep = &r.report;
    println!("VP-STO plan T = {:.2} s, {} samples: {rep:?}", traj.duration(), traj.len());
    assert_eq!(rep.model, PassiveModel::Continuous);
    assert!(rep.min_clearance_m.is_finite() && rep.final_energy.is_finite());
    assert!(rep.max_swing_rad > 1e-3 && rep.max_swing_rad < FRAC_PI_2, "max swing {}", rep.max_swing_rad);
    assert!(rep.final_energy > 0.0);
    let settle = rep.settle_time_s.expect("the damped grapple settles within the cap");
    assert!((0.0..SwingSettings::DEFAULT_SETTLE_CAP_S).contains(&settle));
    for (a, b) in r.trajectory.q.iter().zip(&traj.q) {
        for &j in &ACTUATED {
            assert_eq!(a[j], b[j], "actuated joints follow the plan");
        }
    }
    assert!(r.trajectory.q.iter().all(|q| q.iter().all(|v| v.is_finite())));

    // Convergence in the sub-step count against a 64-step reference.
    let swing_with = |n: usize| {
        let h = traj.dt / n as f64;
        let mut s =
            SwingReplay::with_settings(&model, SwingSettings { max_substep_s: h, ..Default::default() });
        assert_eq!(s.substeps(traj.dt), n);
        s.swing(&model, traj).unwrap()
    };
    let default_n = replay.substeps(traj.dt);
    assert_eq!(default_n, 1, "20 ms steps: one per 0.02 s interval");
    let reference = swing_with(64);
    let mut chosen_err = f64::NAN;
    for n in [1, 2, 4, 8, 16] {
        let s = swing_with(n);
        let err = s.q.iter().zip(&reference.q).map(|(a, b)| (a - b).amax()).fold(0.0, f64::max);
        println!(
            "RK4 sub-steps {n:>2} (h = {:.1} ms): max |Δq5, Δq6| vs 64 = {err:.2e} rad",
            1e3 * traj.dt / n as f64
        );
        if n == default_n {
            chosen_err = err;
        }
    }
    assert!(chosen_err < 1e-5, "the default sub-step count is off by {chosen_err} rad");

    // Cost: the swing alone and the whole replay (swing, dense validation, settling).
    let reps = 20;
    let t0 = std::time::Instant::now();
    for _ in 0..reps {
        std::hint::black_box(replay.swing(&model, traj).unwrap());
    }
    let swing_ms = t0.elapsed().as_secs_f64() * 1e3 / reps as f64;
    let t0 = std::time::Instant::now();
    for _ in 0..reps {
        std::hint::black_box(replay.replay(&model, &mut checker, traj, &goal).unwrap());
    }
    let replay_ms = t0.elapsed().as_secs_f64() * 1e3 / reps as f64;
    let t0 = std::time::Instant::now();
    for _ in 0..reps {
        std::hint::black_box(craneplan::planners::validation::validate(&model, &mut checker, traj, &goal));
    }
    let validate_ms = t0.elapsed().as_secs_f64() * 1e3 / reps as f64;
    println!(
        "timing ({} samples, dt {} s): swing {swing_ms:.2} ms, full replay {replay_ms:.2} ms (of which a plain validate {validate_ms:.2} ms; settling tail {} samples)",
        traj.len(),
        traj.dt,
        r.settling.len()
    );
}

/// The discrete state equation (4.10) at Ts = 0.1 s amplifies a free swing: with
/// `q̈ = −ω² θ − 2ζω θ̇` held over a step, the step matrix has determinant
/// `1 + ½ (ω Ts)² − 2ζω Ts`, so the amplitude grows by its square root per step; in
/// continuous time it decays as `e^(−ζω t)`. Both from a 0.05 rad deflection, crane at rest.
#[test]
fn discrete_model_amplifies_a_free_swing() {
    let model = Model::default_crane();
    let qa = model.start_qa;
    let eq = hanging_equilibrium(&model, &qa);
    let mut q0 = assemble(&qa, eq.q5 + 0.05, eq.q6);
    let n = 100;
    let rest = |q0: JointVector| Trajectory {
        dt: model.sampling_time,
        q: vec![q0; n + 1],
        qd: vec![JointVector::zeros(); n + 1],
        u: Some(vec![ActuatedVector::zeros(); n]),
    };
    // Small-swing ω and ζ from the period and decay of the fine integration itself are
    // what is compared against; here the closed forms use the q5 pendulum of the
    // telescope test: 2π/ω = 2.118 s, ζω = c / (2I).
    let (omega, zeta_omega) = (2.0 * PI / 2.118, model.viscous_friction[NON_ACTUATED[0]] / (2.0 * 226.36));
    let h = model.sampling_time;
    let growth = (1.0 + 0.5 * (omega * h).powi(2) - 2.0 * zeta_omega * h).sqrt();
    let amplitude = |t: &Trajectory, from: usize| {
        t.q[from..].iter().map(|q| (q[NON_ACTUATED[0]] - eq.q5).abs()).fold(0.0, f64::max)
    };
    let window = 22; // one period
    let mut d = SwingReplay::with_settings(
        &model,
        SwingSettings { model: Some(PassiveModel::Discrete), ..Default::default() },
    );
    let mut c = SwingReplay::with_settings(
        &model,
        SwingSettings { model: Some(PassiveModel::Continuous), ..Default::default() },
    );
    let (sd, sc) = (d.swing(&model, &rest(q0)).unwrap(), c.swing(&model, &rest(q0)).unwrap());
    let mid = (n - window / 2) as f64 * h;
    let (ad, ac) = (amplitude(&sd, n - window) / 0.05, amplitude(&sc, n - window) / 0.05);
    let (pd, pc) = (growth.powf(mid / h), (-zeta_omega * mid).exp());
    println!(
        "after ~{mid:.1} s: amplitude ×{ad:.2} under (4.10) (closed form ×{pd:.2}), ×{ac:.3} in continuous time (×{pc:.3})"
    );
    assert!(ad > 2.0 && (ad / pd - 1.0).abs() < 0.25, "discrete growth {ad} vs {pd}");
    assert!(ac < 1.0 && (ac / pc - 1.0).abs() < 0.05, "continuous decay {ac} vs {pc}");
    // The settling tail of a replay is continuous: a deflected grapple settles as the
    // energy decay e^(−c t / I) = e^(−2ζω t) of the damped pendulum says.
    q0[NON_ACTUATED[0]] = eq.q5 + 0.5;
    let short = Trajectory {
        dt: h,
        q: vec![q0; 2],
        qd: vec![JointVector::zeros(); 2],
        u: Some(vec![ActuatedVector::zeros()]),
    };
    let scene = Scenario::none().scene();
    let mut checker = CollisionChecker::new(&model, &scene);
    let r = d.replay(&model, &mut checker, &short, &qa).unwrap();
    let e0 = r.report.final_energy;
    let predicted = (e0 / SwingSettings::DEFAULT_SETTLE_ENERGY).ln() / (2.0 * zeta_omega);
    println!(
        "energy {e0:.4} at the end: settles after {:?} s (energy decay predicts {predicted:.1} s)",
        r.report.settle_time_s
    );
    let t = r.report.settle_time_s.expect("settles within the cap");
    assert!((t / predicted - 1.0).abs() < 0.1, "settling {t} s vs {predicted} s");
}

/// The swing-aware verdict (`SwingReplay::collision_free`: the settling tail on the fixed
/// base, the grapple's bodies alone after the tail's first point) is the full replay's
/// (`replay(..).report.collision_free`: the general dense checks with signed distances of
/// every crane body) on 60 VP-STO plans in the three scenario kinds, with one replay
/// reused for all plans as the planners do; plans that collide only while swinging occur.
#[test]
fn swing_verdict_is_the_full_replay_on_vpsto_plans() {
    use craneplan::learning::dataset::{DatasetSpec, Expert, ScenarioKind};
    use craneplan::planners::RunControl;
    use craneplan::planners::validation::validate;
    use craneplan::planning::{NetworkChoice, Planner, PlannerSettings, Problem};
    let model = Model::default_crane();
    let none = RunControl::default();
    let (mut replay, mut reference) = (SwingReplay::new(&model), SwingReplay::new(&model));
    let (mut plans, mut free, mut swing_only) = (0, 0, 0);
    for kind in [ScenarioKind::Wall, ScenarioKind::Trees, ScenarioKind::None] {
        let mut spec = DatasetSpec::new(kind, Expert::Vpsto, 20, 2024);
        spec.per_layout = 10;
        for k in 0..20 {
            let Some(s) = spec.problem(&model, k) else { continue };
            let Ok(p) = Problem::new(&model, s.scenario, None, s.goal) else { continue };
            let mut settings = PlannerSettings::seeded(spec.expert_seed(k));
            settings.vpsto.max_iterations = 40;
            let Ok(o) = craneplan::planning::plan(
                &model,
                Planner::Vpsto,
                &p,
                &settings,
                NetworkChoice::Shipped,
                &none,
            ) else {
                continue;
            };
            let mut checker = CollisionChecker::new(&model, &p.scenario.scene());
            let t = &o.trajectory;
            let full =
                reference.replay(&model, &mut checker, t, &p.goal_qa).is_ok_and(|r| r.report.collision_free);
            assert_eq!(replay.collision_free(&model, &mut checker, t), full, "{kind:?} problem {k}");
            // Both verdicts in one pass: the plan's dense verdict and the replay's.
            let dense = craneplan::planners::validation::collision_free_dense(&model, &mut checker, t);
            assert_eq!(
                replay.verdicts(&model, &mut checker, t),
                (dense, dense && full),
                "{kind:?} problem {k}"
            );
            plans += 1;
            free += usize::from(full);
            swing_only += usize::from(!full && validate(&model, &mut checker, t, &p.goal_qa).collision_free);
        }
    }
    println!("{plans} plans: {free} swing-free, {swing_only} colliding only swinging");
    assert!(plans >= 50, "{plans} plans");
    assert!(free > 0 && swing_only > 0, "{free} free, {swing_only} colliding only swinging");
}
