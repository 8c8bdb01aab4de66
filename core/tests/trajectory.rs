use approx::assert_relative_eq;
use craneplan::Model;
use craneplan::kinematics::hanging_configuration;
use craneplan::model::ActuatedVector;
use craneplan::trajectory::{
    HangingOffset, MinAccelerationPrior, Spline, SplineBasis, crane_trajectory, eval_scalar, knot_velocities,
    min_duration,
};
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn example() -> Spline {
    let start = [0.0, 1.0, -0.5];
    let goal = [1.0, -1.0, 2.0];
    let via: Vec<Vec<f64>> =
        (1..9).map(|i| vec![(i as f64 * 0.7).sin(), 0.3 * i as f64 - 1.0, (i as f64).cos()]).collect();
    Spline::through(&start, &via, &goal)
}

#[test]
fn interpolates_knots_and_clamps_ends() {
    let sp = example();
    let n = sp.knots.nrows();
    for i in 0..n {
        let (q, _, _) = sp.eval(i as f64 / (n - 1) as f64);
        for j in 0..3 {
            assert_relative_eq!(q[j], sp.knots[(i, j)], epsilon = 1e-12);
        }
    }
    let (_, v0, _) = sp.eval(0.0);
    let (_, v1, _) = sp.eval(1.0);
    assert!(v0.amax() < 1e-12 && v1.amax() < 1e-12);
}

#[test]
fn derivatives_match_finite_differences_and_acceleration_is_continuous() {
    let sp = example();
    let h = 1e-6;
    for k in 1..200 {
        let s = k as f64 / 200.0 + 1e-4;
        if s >= 1.0 - 2.0 * h {
            continue;
        }
        let (qm, dm, _) = sp.eval(s - h);
        let (qp, dp, _) = sp.eval(s + h);
        let (_, d, dd) = sp.eval(s);
        for j in 0..3 {
            assert_relative_eq!((qp[j] - qm[j]) / (2.0 * h), d[j], epsilon = 1e-5, max_relative = 1e-6);
            assert_relative_eq!((dp[j] - dm[j]) / (2.0 * h), dd[j], epsilon = 1e-3, max_relative = 1e-5);
        }
    }
    // C²: acceleration continuous across interior knots.
    for i in 1..9 {
        let s = i as f64 / 9.0;
        let (_, _, a) = sp.eval(s - 1e-9);
        let (_, _, b) = sp.eval(s + 1e-9);
        assert!((a - b).amax() < 1e-5, "acceleration jumps at knot {i}");
    }
}

#[test]
fn basis_matches_direct_evaluation() {
    let sp = example();
    let basis = SplineBasis::uniform(10, 100);
    let q = &basis.pos * &sp.knots;
    let dq = &basis.vel * &sp.knots;
    let ddq = &basis.acc * &sp.knots;
    for (k, &s) in basis.phases.iter().enumerate() {
        let (a, b, c) = sp.eval(s);
        for j in 0..3 {
            assert_relative_eq!(q[(k, j)], a[j], epsilon = 1e-12);
            assert_relative_eq!(dq[(k, j)], b[j], epsilon = 1e-10);
            assert_relative_eq!(ddq[(k, j)], c[j], epsilon = 1e-8);
        }
    }
    assert_eq!(basis.phases[0], 0.0);
}

#[test]
fn min_duration_makes_tightest_limit_active() {
    let sp = example();
    let basis = SplineBasis::uniform(10, 100);
    let (vmax, amax) = ([1.0, 0.8, 2.0], [4.0, 6.0, 3.0]);
    let t = sp.min_duration(&basis, &vmax, &amax);
    let dq = &basis.vel * &sp.knots / t;
    let ddq = &basis.acc * &sp.knots / (t * t);
    let mut worst: f64 = 0.0;
    for j in 0..3 {
        for k in 0..basis.len() {
            let r = (dq[(k, j)].abs() / vmax[j]).max(ddq[(k, j)].abs() / amax[j]);
            assert!(r <= 1.0 + 1e-12, "limit violated: {r}");
            worst = worst.max(r);
        }
    }
    assert_relative_eq!(worst, 1.0, epsilon = 1e-12);
}

#[test]
fn rest_to_rest_without_via_deviation_is_analytic() {
    // Two knots: the cubic 3s² − 2s³ (smoothstep): q' max 1.5 at s = 1/2, |q''| max 6 at the
    // ends. T = max(1.5 d / v, sqrt(6 d / a)).
    let v = knot_velocities(&[0.0, 2.0]);
    assert_eq!(v, vec![0.0, 0.0]);
    let (q, dq, ddq) = eval_scalar(&[0.0, 2.0], &v, 0.5);
    assert_relative_eq!(q, 1.0, epsilon = 1e-14);
    assert_relative_eq!(dq, 3.0, epsilon = 1e-14);
    assert_relative_eq!(ddq, 0.0, epsilon = 1e-12);
    let sp = Spline::new(DMatrix::from_row_slice(2, 1, &[0.0, 2.0]));
    let basis = SplineBasis::uniform(2, 101);
    let t = sp.min_duration(&basis, &[1.0], &[100.0]);
    assert_relative_eq!(t, 3.0, epsilon = 1e-12);
    let t = sp.min_duration(&basis, &[100.0], &[3.0]);
    assert_relative_eq!(t, 2.0, epsilon = 1e-12);
    // Zero motion → zero duration.
    let z = Spline::new(DMatrix::from_row_slice(3, 1, &[1.0, 1.0, 1.0]));
    assert!(z.min_duration(&SplineBasis::uniform(3, 10), &[1.0], &[1.0]) < 1e-6);
    // A constant spline with a pure-velocity closed form for the dense matrices.
    let dq = DMatrix::from_row_slice(2, 1, &[0.5, -2.0]);
    let ddq = DMatrix::from_row_slice(2, 1, &[0.0, 0.0]);
    assert_relative_eq!(min_duration(&dq, &ddq, &[1.0], &[1.0]), 2.0);
}

#[test]
fn prior_mean_is_affine_and_whitening_consistent() {
    let basis = SplineBasis::uniform(10, 100);
    let prior = MinAccelerationPrior::new(&basis);
    assert_eq!(prior.mean_shape.len(), 8);
    // Monotone from 0 to 1 and symmetric: shape(s) + shape(1 − s) = 1.
    for i in 0..8 {
        assert!(prior.mean_shape[i] > 0.0 && prior.mean_shape[i] < 1.0);
        assert_relative_eq!(prior.mean_shape[i] + prior.mean_shape[7 - i], 1.0, epsilon = 1e-9);
    }
    let id = &prior.chol * &prior.chol_inv;
    assert!((id - DMatrix::identity(8, 8)).amax() < 1e-9);
}

#[test]
fn crane_sampling_hangs_the_grapple() {
    let model = Model::default_crane();
    let hanging = HangingOffset::new(&model);
    // The tabulated hanging value agrees with the exact equilibrium.
    for &q7 in &[-2.9, -1.0, 0.0, 0.4, 2.5] {
        let mut qa = model.start_qa;
        qa[1] += 0.2;
        qa[4] = q7;
        let exact = hanging_configuration(&model, &qa);
        let approx = hanging.configuration(&qa);
        assert!((exact - approx).amax() < 2e-3, "q7 = {q7}: {:?}", exact - approx);
    }
    let start = model.start_qa;
    let goal = ActuatedVector::from_column_slice(&[1.0, 0.3, -0.4, 0.5, 0.8]);
    let via: Vec<Vec<f64>> =
        (1..9).map(|i| (start + (goal - start) * (i as f64 / 9.0)).iter().copied().collect()).collect();
    let sp = Spline::through(start.as_slice(), &via, goal.as_slice());
    let traj = crane_trajectory(&sp, 4.0, 0.02, &hanging);
    assert_relative_eq!(traj.duration(), 4.0, epsilon = 1e-9);
    assert!(traj.qd[0].amax() < 1e-12 && traj.qd.last().unwrap().amax() < 1e-12);
    let last = traj.q.last().unwrap();
    assert_relative_eq!(last[0], 1.0, epsilon = 1e-12);
    assert_relative_eq!(last[6], 0.8, epsilon = 1e-12);
}

#[test]
fn exact_min_duration_is_analytic_and_bounds_every_sampling() {
    // Smoothstep with an even K: the velocity peak at s = 1/2 falls between samples, so
    // the sampled T is too short and the exact one is 1.5 d / v.
    let sp = Spline::new(DMatrix::from_row_slice(2, 1, &[0.0, 2.0]));
    assert_relative_eq!(sp.exact_min_duration(&[1.0], &[100.0]), 3.0, epsilon = 1e-12);
    assert_relative_eq!(sp.exact_min_duration(&[100.0], &[3.0]), 2.0, epsilon = 1e-12);
    assert!(sp.min_duration(&SplineBasis::uniform(2, 100), &[1.0], &[100.0]) < 3.0);
    // Random splines: the exact T is at least the T of a dense sampling (10 001 phases)
    // and within the sampling's resolution of it.
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for _ in 0..20 {
        let knots =
            DMatrix::from_fn(10, 3, |i, _| if i == 0 || i == 9 { 0.0 } else { rng.random_range(-1.0..1.0) });
        let sp = Spline::new(knots);
        let (v, a) = ([1.0, 0.8, 1.2], [4.0, 6.0, 3.0]);
        let exact = sp.exact_min_duration(&v, &a);
        let dense = sp.min_duration(&SplineBasis::uniform(10, 10_001), &v, &a);
        assert!(exact >= dense - 1e-12, "exact {exact} < dense {dense}");
        assert!(exact <= dense * (1.0 + 1e-4), "exact {exact} ≫ dense {dense}");
    }
}

/// The hanging-offset tables kept for the process are the tables built anew, bit for bit,
/// and a changed model (a heavier grapple: another equilibrium) gets its own table, not
/// the kept one.
#[test]
fn kept_hanging_offset_tables_are_the_built_ones() {
    let model = Model::default_crane();
    let built = HangingOffset::build(&model, HangingOffset::DEFAULT_POINTS);
    for _ in 0..3 {
        assert_eq!(HangingOffset::new(&model), built);
        assert_eq!(HangingOffset::new(&model.clone()), built);
    }
    assert_eq!(HangingOffset::with_points(&model, 12), HangingOffset::build(&model, 12));
    let mut changed = model.clone();
    let last = changed.bodies.len() - 1;
    changed.bodies[last].inertia.com.x += 0.2;
    changed.bodies[last].inertia.mass *= 3.0;
    let other = HangingOffset::new(&changed);
    assert_eq!(other, HangingOffset::build(&changed, HangingOffset::DEFAULT_POINTS));
    assert_ne!(other, built, "the changed grapple hangs elsewhere");
    assert_eq!(HangingOffset::new(&model), built);
}
