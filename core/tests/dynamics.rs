//! Dynamics against independent truths: structural properties of D(q), RNEA/CRBA
//! consistency, the potential-energy gradient (dual numbers through kinematics only),
//! energy conservation and decay of the free pendulum, the analytic compound-pendulum
//! period (from the URDF link inertias by the parallel-axis theorem), and exact step
//! Jacobians against finite differences.

use craneplan::dynamics::{
    self, State, bias, continuous_acceleration, crba, friction, grapple_energy, join_state,
    non_actuated_acceleration, rnea, split_state, state_at_rest, step,
};
use craneplan::kinematics::{self, forward_kinematics, frame_placement, hanging_equilibrium};
use craneplan::model::{
    ACTUATED, ActuatedVector, Data, JointVector, Model, NON_ACTUATED, NQ, actuated_part, assemble,
};
use nalgebra::{Cholesky, Matrix3, SymmetricEigen, Vector3};
use nalgebra::{Const, U1};
use num_dual::{Dual64, DualSVec64};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

fn random_q(rng: &mut impl Rng, model: &Model) -> JointVector {
    let l = &model.limits;
    let mut q = JointVector::from_fn(|i, _| rng.random_range(l.position_lower[i]..l.position_upper[i]));
    q[4] = rng.random_range(-PI..PI);
    q
}

fn random_vector(rng: &mut impl Rng, scale: &JointVector) -> JointVector {
    JointVector::from_fn(|i, _| rng.random_range(-1.0..1.0) * scale[i])
}

fn rel_err(a: &[f64], b: &[f64]) -> f64 {
    let diff: f64 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt();
    let norm: f64 = b.iter().map(|y| y * y).sum::<f64>().sqrt();
    diff / norm.max(1e-300)
}

/// The model without joint friction (an energy-conserving pendulum).
fn frictionless() -> Model {
    let mut m = Model::default_crane();
    m.viscous_friction = JointVector::zeros();
    m
}

#[test]
fn mass_matrix_is_symmetric_positive_definite_for_500_random_configurations() {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (mut min_eig, mut worst_asym, mut worst_cond_na): (f64, f64, f64) = (f64::INFINITY, 0.0, 0.0);
    for _ in 0..500 {
        let q = random_q(&mut rng, &model);
        let d = crba(&model, &mut data, &q);
        let asym = (d - d.transpose()).abs().max() / d.abs().max();
        worst_asym = worst_asym.max(asym);
        assert!(asym < 1e-12, "D not symmetric at q = {q:?}: {asym:e}");
        assert!(Cholesky::new(d).is_some(), "Cholesky of D failed at q = {q:?}");
        let eig = SymmetricEigen::new(d).eigenvalues;
        min_eig = min_eig.min(eig.min());
        assert!(eig.min() > 0.0, "D has eigenvalue {} at q = {q:?}", eig.min());
        let [i5, i6] = NON_ACTUATED;
        let dna = nalgebra::Matrix2::new(d[(i5, i5)], d[(i5, i6)], d[(i6, i5)], d[(i6, i6)]);
        let e = SymmetricEigen::new(dna).eigenvalues;
        worst_cond_na = worst_cond_na.max(e.max() / e.min());
    }
    println!(
        "min eigenvalue of D: {min_eig:.4e}, worst asymmetry {worst_asym:.1e}, worst cond(D_na) {worst_cond_na:.2}"
    );
}

#[test]
fn rnea_equals_crba_times_qdd_plus_bias() {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let vel = model.limits.velocity * 2.0;
    let acc = JointVector::from_element(3.0);
    let mut worst: f64 = 0.0;
    for _ in 0..500 {
        let q = random_q(&mut rng, &model);
        let qd = random_vector(&mut rng, &vel);
        let qdd = random_vector(&mut rng, &acc);
        let tau = rnea(&model, &mut data, &q, &qd, &qdd);
        let d = crba(&model, &mut data, &q);
        let h = bias(&model, &mut data, &q, &qd);
        let expect = d * qdd + h;
        let e = rel_err(tau.as_slice(), expect.as_slice());
        worst = worst.max(e);
        assert!(e < 1e-9, "rnea != D qdd + h at q = {q:?}: rel err {e:e}");
        // The combined entry point must agree with the separate ones.
        let (d2, h2) = dynamics::mass_matrix_and_bias(&model, &mut data, &q, &qd);
        assert!((d2 - d).abs().max() < 1e-12 && (h2 - h).abs().max() < 1e-9);
    }
    println!("worst relative error rnea vs crba*qdd+bias: {worst:.2e}");
}

#[test]
fn gravity_is_gradient_of_potential_energy_by_dual_numbers() {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    let mut dual_data = Data::<Dual64>::new(&model);
    let all: Vec<usize> = (0..model.bodies.len()).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let mut worst: f64 = 0.0;
    for _ in 0..200 {
        let q = random_q(&mut rng, &model);
        let g = dynamics::gravity(&model, &mut data, &q);
        // dV/dq_k through forward kinematics and the body centres of mass only.
        let grad = JointVector::from_fn(|k, _| {
            let qk = JointVector::from_fn(|i, _| Dual64::new(q[i], if i == k { 1.0 } else { 0.0 }));
            forward_kinematics(&model, &mut dual_data, &qk);
            kinematics::potential_energy(&model, &dual_data, &all).eps
        });
        let e = rel_err(g.as_slice(), grad.as_slice());
        worst = worst.max(e);
        assert!(e < 1e-9, "g != dV/dq at q = {q:?}: {g:?} vs {grad:?} (rel {e:e})");
    }
    println!("worst relative error g vs grad V: {worst:.2e}");
}

#[test]
fn non_actuated_joints_get_zero_torque() {
    // (4.9) must make the q5, q6 rows of (4.4) vanish for any u: τ_na = 0.
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(14);
    for _ in 0..200 {
        let q = random_q(&mut rng, &model);
        let qd = random_vector(&mut rng, &model.limits.velocity);
        let u = ActuatedVector::from_fn(|i, _| rng.random_range(-1.0..1.0) * model.limits.acceleration[i]);
        let qdd = continuous_acceleration(&model, &mut data, &q, &qd, &u);
        for (k, &i) in ACTUATED.iter().enumerate() {
            assert_eq!(qdd[i], u[k]);
        }
        let na = non_actuated_acceleration(&model, &mut data, &q, &qd, &u);
        assert_eq!((na[0], na[1]), (qdd[4], qdd[5]));
        let tau = rnea(&model, &mut data, &q, &qd, &qdd) + friction(&model, &qd);
        let scale = rnea(&model, &mut data, &q, &qd, &JointVector::zeros()).norm();
        for &i in &NON_ACTUATED {
            assert!(tau[i].abs() < 1e-9 * scale, "tau[{i}] = {} at q = {q:?}", tau[i]);
        }
    }
}

/// One classical RK4 step of the continuous dynamics with `u = 0`.
fn rk4(model: &Model, data: &mut Data, x: &State, dt: f64) -> State {
    let u = ActuatedVector::zeros();
    let mut f = |x: &State| {
        let (q, qd) = split_state(x);
        join_state(&qd, &continuous_acceleration(model, data, &q, &qd, &u))
    };
    let k1 = f(x);
    let k2 = f(&(x + k1 * (dt / 2.0)));
    let k3 = f(&(x + k2 * (dt / 2.0)));
    let k4 = f(&(x + k3 * dt));
    x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0)
}

/// Total mechanical energy `½ q̇ᵀ D q̇ + V` (all bodies), J.
fn total_energy(model: &Model, data: &mut Data, x: &State) -> f64 {
    let (q, qd) = split_state(x);
    let d = crba(model, data, &q);
    let all: Vec<usize> = (0..model.bodies.len()).collect();
    0.5 * qd.dot(&(d * qd)) + kinematics::potential_energy(model, data, &all)
}

/// The held crane at the start pose with the grapple deflected from equilibrium.
fn deflected_start(model: &Model, d5: f64, d6: f64) -> (State, JointVector) {
    let qa = model.start_qa;
    let eq = hanging_equilibrium(model, &qa);
    let q_eq = assemble(&qa, eq.q5, eq.q6);
    (state_at_rest(&assemble(&qa, eq.q5 + d5, eq.q6 + d6)), q_eq)
}

#[test]
fn frictionless_pendulum_conserves_energy_over_20_s() {
    let model = frictionless();
    let mut data = Data::new(&model);
    let (mut x, q_eq) = deflected_start(&model, 25f64.to_radians(), 12f64.to_radians());
    let e_rest = total_energy(&model, &mut data, &state_at_rest(&q_eq));
    // Compare against the swing energy (above the equilibrium), not against the crane's
    // huge absolute potential energy, so that 0.1 % means something.
    let e0 = total_energy(&model, &mut data, &x) - e_rest;
    let dt = 1e-3;
    let mut worst: f64 = 0.0;
    for _ in 0..20_000 {
        x = rk4(&model, &mut data, &x, dt);
        let e = total_energy(&model, &mut data, &x) - e_rest;
        worst = worst.max((e - e0).abs() / e0);
    }
    let (q, _) = split_state(&x);
    for &i in &ACTUATED {
        assert_eq!(q[i], state_at_rest(&q_eq)[i], "held joint q{} moved", i + 1);
    }
    // The grapple energy measure sees the same conserved quantity.
    let (q, qd) = split_state(&x);
    let ge = grapple_energy(&model, &mut data, &q, &qd);
    println!("swing energy {e0:.4} J, worst relative drift over 20 s: {worst:.2e}; grapple energy {ge:?}");
    assert!(((ge.kinetic + ge.potential) - e0).abs() / e0 < 1e-3);
    assert!(worst < 1e-3, "energy drift {worst:e} exceeds 0.1 %");
}

#[test]
fn friction_makes_the_pendulum_energy_decay() {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    let (mut x, _) = deflected_start(&model, 25f64.to_radians(), 12f64.to_radians());
    let energy = |data: &mut Data, x: &State| {
        let (q, qd) = split_state(x);
        let e = grapple_energy(&model, data, &q, &qd);
        e.kinetic + e.potential
    };
    // Power balance: dE/dt = -q̇ᵀ F q̇, integrated by the trapezoidal rule.
    let dissipation = |x: &State| {
        let (_, qd) = split_state(x);
        qd.dot(&friction(&model, &qd))
    };
    let e0 = energy(&mut data, &x);
    let (mut prev, mut dissipated, mut p_prev) = (e0, 0.0, dissipation(&x));
    let dt = 1e-3;
    for k in 1..=20_000 {
        x = rk4(&model, &mut data, &x, dt);
        let p = dissipation(&x);
        dissipated += 0.5 * (p + p_prev) * dt;
        p_prev = p;
        if k % 10 == 0 {
            let e = energy(&mut data, &x);
            assert!(e <= prev + 1e-9 * e0, "energy rose at t = {:.3} s: {prev} -> {e}", k as f64 * dt);
            prev = e;
        }
    }
    let balance = (e0 - prev - dissipated).abs() / e0;
    println!(
        "grapple energy {e0:.3} J -> {prev:.3} J after 20 s with friction; \
         friction work {dissipated:.3} J, balance error {balance:.1e}"
    );
    assert!(prev < 0.5 * e0, "energy only decayed to {prev} J from {e0} J");
    assert!(balance < 1e-5, "energy lost {} J but friction did {dissipated} J", e0 - prev);
}

/// Upward zero crossings of `signal - offset`, linearly interpolated, in seconds.
fn upward_crossings(samples: &[(f64, f64)], offset: f64) -> Vec<f64> {
    samples
        .windows(2)
        .filter_map(|w| {
            let ((t0, y0), (t1, y1)) = ((w[0].0, w[0].1 - offset), (w[1].0, w[1].1 - offset));
            (y0 < 0.0 && y1 >= 0.0).then(|| t0 + (t1 - t0) * (-y0) / (y1 - y0))
        })
        .collect()
}

/// Period of small swings of the free joint `coord` (4 = q5, 5 = q6) started 1° off the
/// hanging equilibrium at the start pose: (analytic compound-pendulum period, simulated
/// period, largest excursion of the other free joint), in s, s, rad.
fn compound_pendulum(coord: usize) -> (f64, f64, f64) {
    let model = frictionless();
    let mut data = Data::new(&model);
    let deflection = 1f64.to_radians();
    let (x0, q_eq) = deflected_start(
        &model,
        if coord == 4 { deflection } else { 0.0 },
        if coord == 5 { deflection } else { 0.0 },
    );
    let other = if coord == 4 { 5 } else { 4 };

    // Analytic: a rigid compound pendulum about the joint axis with the other free joint at
    // its equilibrium. I_O, m and d straight from the URDF link inertias (each link alone,
    // in its own frame) and the frame placements, by the parallel-axis theorem; the
    // restoring stiffness is m g⊥ d with g⊥ the part of gravity normal to the axis (the q6
    // axis is tilted by the equilibrium's small off-plumb angle, q5's is horizontal).
    forward_kinematics(&model, &mut data, &q_eq);
    let body = model.bodies.iter().position(|b| b.coord == coord && b.multiplier == 1.0).expect("joint body");
    let moved = model.bodies_moved_by(coord);
    let axis = data.world_m_body[body].rot * model.bodies[body].axis;
    let pivot = data.world_m_body[body].trans;
    let perp = |r: Vector3<f64>| r - axis * axis.dot(&r);
    let (mut i_o, mut mass, mut first_moment) = (0.0, 0.0, Vector3::zeros());
    for (f, frame) in model.frames.iter().enumerate() {
        if frame.inertia.mass == 0.0 || !frame.body.is_some_and(|b| moved.contains(&b)) {
            continue;
        }
        let x = frame_placement(&model, &data, f);
        let c = x.transform_point(&frame.inertia.com);
        let i_c: Matrix3<f64> = x.rot * frame.inertia.rot_inertia * x.rot.transpose();
        i_o += axis.dot(&(i_c * axis)) + frame.inertia.mass * perp(c - pivot).norm_squared();
        mass += frame.inertia.mass;
        first_moment += (c - pivot) * frame.inertia.mass;
    }
    let d = perp(first_moment / mass).norm();
    let g_perp = perp(model.gravity).norm();
    let t_analytic = 2.0 * PI * (i_o / (mass * g_perp * d)).sqrt();

    let dt = 1e-3;
    let mut x = x0;
    let mut samples = vec![(0.0, x[coord])];
    let mut other_amp: f64 = 0.0;
    for k in 1..=12_000 {
        x = rk4(&model, &mut data, &x, dt);
        samples.push((k as f64 * dt, x[coord]));
        other_amp = other_amp.max((x[other] - q_eq[other]).abs());
    }
    let ups = upward_crossings(&samples, q_eq[coord]);
    assert!(ups.len() >= 3, "too few oscillations: {ups:?}");
    let t_sim = (ups[ups.len() - 1] - ups[0]) / (ups.len() - 1) as f64;
    println!(
        "q{} compound pendulum: m = {mass:.2} kg, d = {d:.4} m, I_O = {i_o:.3} kg m², axis tilt {:.3}°; \
         T analytic {t_analytic:.4} s, simulated {t_sim:.4} s ({:+.4} %); q{} excited to {other_amp:.2e} rad",
        coord + 1,
        axis.z.asin().to_degrees(),
        100.0 * (t_sim / t_analytic - 1.0),
        other + 1,
    );
    (t_analytic, t_sim, other_amp)
}

// A 1° amplitude lengthens the period by only θ₀²/16 ≈ 2e-5 (finite-amplitude correction)
// and the other free joint stays nearly still (the q5/q6 coupling is weak at the hanging
// pose), so 0.1 % is a tenth of the 1 % allowed and still leaves ample margin.
#[test]
fn small_q5_swings_have_the_compound_pendulum_period() {
    let (t_analytic, t_sim, _) = compound_pendulum(4);
    assert!((t_sim / t_analytic - 1.0).abs() < 1e-3, "period {t_sim} s vs analytic {t_analytic} s");
}

#[test]
fn small_q6_swings_have_the_compound_pendulum_period() {
    let (t_analytic, t_sim, _) = compound_pendulum(5);
    assert!((t_sim / t_analytic - 1.0).abs() < 1e-3, "period {t_sim} s vs analytic {t_analytic} s");
}

#[test]
fn step_jacobian_by_dual_numbers_matches_finite_differences() {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    let mut dual = Data::<Dual64>::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let mut worst: f64 = 0.0;
    for _ in 0..10 {
        let q = random_q(&mut rng, &model);
        let qd = random_vector(&mut rng, &model.limits.velocity);
        let x = join_state(&q, &qd);
        let u = ActuatedVector::from_fn(|i, _| rng.random_range(-1.0..1.0) * model.limits.acceleration[i]);
        // Inputs: 14 state entries then 5 controls.
        for k in 0..(2 * NQ + 5) {
            let seed = |i: usize| if i == k { 1.0 } else { 0.0 };
            let xd = State::from_fn(|i, _| Dual64::new(x[i], seed(i)));
            let ud = ActuatedVector::from_fn(|i, _| Dual64::new(u[i], seed(2 * NQ + i)));
            let out = step(&model, &mut dual, &xd, &ud);
            let exact = out.map(|v| v.eps);
            // Values must be those of the f64 step.
            let plain = step(&model, &mut data, &x, &u);
            assert!((out.map(|v| v.re) - plain).abs().max() < 1e-12);

            let h = 1e-6;
            let mut shifted = |s: f64| {
                let (mut xs, mut us) = (x, u);
                if k < 2 * NQ {
                    xs[k] += s
                } else {
                    us[k - 2 * NQ] += s
                }
                step(&model, &mut data, &xs, &us)
            };
            let (plus, minus) = (shifted(h), shifted(-h));
            let fd = (plus - minus) / (2.0 * h);
            let err = (exact - fd).abs().max() / (1.0 + exact.abs().max());
            worst = worst.max(err);
            assert!(err < 1e-7, "d step / d input {k}: dual {exact:?} vs fd {fd:?}");
        }
    }
    println!("worst dual-vs-fd step Jacobian error: {worst:.2e}");
}

#[test]
fn step_jacobian_in_one_dual_vector_pass_equals_the_scalar_dual_passes() {
    // The iLQR may take all 19 directions at once (DualSVec64<19>); it must agree with the
    // 19 single-direction passes checked against finite differences above.
    const NIN: usize = 2 * NQ + 5;
    let model = Model::default_crane();
    let mut dual = Data::<Dual64>::new(&model);
    let mut dual_vec = Data::<DualSVec64<NIN>>::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(19);
    for _ in 0..5 {
        let x = join_state(&random_q(&mut rng, &model), &random_vector(&mut rng, &model.limits.velocity));
        let u = ActuatedVector::from_fn(|i, _| rng.random_range(-1.0..1.0) * model.limits.acceleration[i]);
        let xv = State::from_fn(|i, _| DualSVec64::<NIN>::from_re(x[i]).derivative(i));
        let uv = ActuatedVector::from_fn(|i, _| DualSVec64::<NIN>::from_re(u[i]).derivative(2 * NQ + i));
        let out = step(&model, &mut dual_vec, &xv, &uv);
        for k in 0..NIN {
            let seed = |i: usize| if i == k { 1.0 } else { 0.0 };
            let xd = State::from_fn(|i, _| Dual64::new(x[i], seed(i)));
            let ud = ActuatedVector::from_fn(|i, _| Dual64::new(u[i], seed(2 * NQ + i)));
            let column = step(&model, &mut dual, &xd, &ud).map(|v| v.eps);
            for r in 0..2 * NQ {
                let jv = out[r].eps.unwrap_generic(Const::<NIN>, U1)[k];
                assert!(
                    (jv - column[r]).abs() <= 1e-12 * (1.0 + column[r].abs()),
                    "J[{r},{k}]: {jv} vs {}",
                    column[r]
                );
            }
        }
    }
}

#[test]
fn held_crane_at_hanging_equilibrium_stays_there() {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(18);
    for _ in 0..20 {
        let qa = actuated_part(&random_q(&mut rng, &model));
        let q = kinematics::hanging_configuration(&model, &qa);
        let x = state_at_rest(&q);
        let mut next = x;
        for _ in 0..50 {
            next = step(&model, &mut data, &next, &ActuatedVector::zeros());
        }
        assert!((next - x).abs().max() < 1e-9, "drifted from equilibrium: {:?}", next - x);
    }
}

#[test]
fn grapple_energy_is_normalised_to_90_degrees() {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    let qa = model.start_qa;
    let eq = hanging_equilibrium(&model, &qa);
    let rest = JointVector::zeros();
    let at = |d5: f64| assemble(&qa, eq.q5 + d5, eq.q6);
    let e0 = grapple_energy(&model, &mut data, &at(0.0), &rest);
    assert!(e0.normalized.abs() < 1e-9 && e0.kinetic == 0.0, "{e0:?}");
    for sign in [1.0, -1.0] {
        let e = grapple_energy(&model, &mut data, &at(sign * PI / 2.0), &rest);
        assert!((e.normalized - 1.0).abs() < 1e-6, "±90°: {e:?}");
    }
    let e = grapple_energy(&model, &mut data, &at(0.3), &rest);
    assert!((e.normalized - (1.0 - 0.3f64.cos())).abs() < 1e-6, "pure q5 swing: {e:?}");
    // Kinetic part: ½ q̇_naᵀ D_na q̇_na, and the actuated rates do not count.
    let mut qd = JointVector::zeros();
    qd[4] = 0.5;
    let d = crba(&model, &mut data, &at(0.0));
    let e = grapple_energy(&model, &mut data, &at(0.0), &qd);
    assert!((e.kinetic - 0.125 * d[(4, 4)]).abs() < 1e-12);
    qd[0] = 0.3;
    let e2 = grapple_energy(&model, &mut data, &at(0.0), &qd);
    assert_eq!(e.kinetic, e2.kinetic);
    println!("grapple energy reference (90°): {:.2} J", e0.reference);
}

/// The q5, q6 rows of the mass matrix without the rest of the CRBA are bit for bit the
/// full CRBA's.
#[test]
fn non_actuated_rows_are_the_full_crba_rows() {
    let model = Model::default_crane();
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let mut data = Data::new(&model);
    for _ in 0..50 {
        let q = random_q(&mut rng, &model);
        forward_kinematics(&model, &mut data, &q);
        let full = dynamics::crba_after_fk(&model, &mut data);
        let rows = dynamics::non_actuated_rows_after_fk(&model, &mut data);
        for (r, &i) in NON_ACTUATED.iter().enumerate() {
            for j in 0..NQ {
                assert_eq!(rows[(r, j)].to_bits(), full[(i, j)].to_bits(), "row {i}, column {j}");
            }
        }
    }
}
