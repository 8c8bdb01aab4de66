use craneplan::planners::StopKind;
use craneplan::planners::vpsto::cmaes::{Cmaes, CmaesOptions};

fn run(
    f: fn(&[f64]) -> f64,
    n: usize,
    seed: u64,
    max_iterations: usize,
) -> craneplan::planners::vpsto::cmaes::CmaesResult {
    let opts = CmaesOptions { sigma0: 0.5, max_iterations, seed, ..CmaesOptions::default() };
    Cmaes::new(&vec![0.7; n], opts).minimize(|pop, out| {
        for (k, v) in out.iter_mut().enumerate() {
            *v = f(&pop[k * n..(k + 1) * n]);
        }
    })
}

fn sphere(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum()
}

fn ellipsoid(x: &[f64]) -> f64 {
    let n = x.len() as f64;
    x.iter().enumerate().map(|(i, v)| 1e6f64.powf(i as f64 / (n - 1.0)) * v * v).sum()
}

fn rosenbrock(x: &[f64]) -> f64 {
    x.windows(2).map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2)).sum()
}

#[test]
fn cmaes_sphere() {
    let r = run(sphere, 10, 1, 2000);
    assert!(r.f_best < 1e-10, "{r:?}");
    assert_ne!(r.stop.kind, StopKind::IterationCap);
}

#[test]
fn cmaes_ellipsoid() {
    let r = run(ellipsoid, 10, 2, 5000);
    assert!(r.f_best < 1e-8, "{r:?}");
}

#[test]
fn cmaes_rosenbrock() {
    let r = run(rosenbrock, 8, 3, 5000);
    assert!(r.f_best < 1e-8, "{:?} {}", r.stop, r.f_best);
    assert!(r.x_best.iter().all(|v| (v - 1.0).abs() < 1e-3));
}

#[test]
fn cmaes_is_deterministic_for_a_seed() {
    let a = run(rosenbrock, 6, 7, 300);
    let b = run(rosenbrock, 6, 7, 300);
    let c = run(rosenbrock, 6, 8, 300);
    assert_eq!(a, b);
    assert_ne!(a.x_best, c.x_best);
}

use craneplan::Model;
use craneplan::collision::CollisionChecker;
use craneplan::planners::goals::GoalSampler;
use craneplan::planners::vpsto::{
    Rollouts, ViaPointSpace, VpstoSettings, mirror, optimize, per_candidate, plan,
};
use craneplan::scene::Scene;

#[test]
fn whitening_round_trips_and_rollout_matches_spline() {
    let space = ViaPointSpace::new(&[0.0, 1.0], &[2.0, -1.0], &[1.0, 1.0], &[2.0, 2.0], 10, 50);
    let x: Vec<f64> = (0..space.dim()).map(|i| (i as f64 * 0.37).sin()).collect();
    let via = space.via_points(&x);
    let back = space.whiten(&via);
    for (a, b) in x.iter().zip(&back) {
        assert!((a - b).abs() < 1e-9);
    }
    let ro = space.rollout(&x);
    let sp = space.spline(&x);
    for (k, &s) in space.basis.phases.iter().enumerate() {
        let (q, _, _) = sp.eval(s);
        for j in 0..2 {
            assert!((ro.position(0, k, j) - q[j]).abs() < 1e-9);
        }
    }
    let t = ro.duration(0, &space.v_max, &space.a_max);
    assert!((t - sp.min_duration(&space.basis, &space.v_max, &space.a_max)).abs() < 1e-9);
    assert_eq!(ro.violations(0, t, &space.v_max, &space.a_max), 0);
    assert!(ro.violations(0, 0.5 * t, &space.v_max, &space.a_max) > 0);
    // The straight line reproduces equally spaced via-points.
    let line = space.via_points(&space.straight_line());
    assert!((line[0][0] - 2.0 / 9.0).abs() < 1e-9);
}

/// The durations of a whole population (taken from knot values and the sampled extremes
/// per segment) equal the closed form over the full K-phase basis of each candidate's own
/// spline, including phases that fall exactly on knots (K = 100, N = 10: every 11th), and
/// so do the positions (37 candidates × 5 joints: whole SIMD blocks and a remainder).
#[test]
fn population_durations_match_the_full_basis() {
    let space = mirror::space();
    let lambda = 37;
    let pop: Vec<f64> =
        (0..lambda * space.dim()).map(|i| 1.5 * ((i * 7919 % 1000) as f64 / 500.0 - 1.0)).collect();
    let ro = space.rollout(&pop);
    for c in 0..lambda {
        let x = &pop[c * space.dim()..(c + 1) * space.dim()];
        let expected = space.spline(x).min_duration(&space.basis, &space.v_max, &space.a_max);
        let t = ro.duration(c, &space.v_max, &space.a_max);
        assert!((t - expected).abs() < 1e-12 * expected, "candidate {c}: {t} vs {expected}");
        // Positions at every phase (SIMD blocks and the remainder columns alike) are the
        // candidate's own spline.
        let sp = space.spline(x);
        for (k, (&s, p)) in space.basis.phases.iter().zip(ro.phases(c)).enumerate() {
            let p: Vec<f64> = p.collect();
            assert_eq!(p.len(), space.dof);
            let (q, _, _) = sp.eval(s);
            for j in 0..space.dof {
                assert!(
                    (p[j] - q[j]).abs() < 1e-12,
                    "candidate {c}, phase {k}, joint {j}: {} vs {}",
                    p[j],
                    q[j]
                );
                assert_eq!(p[j], ro.position(c, k, j));
            }
        }
        assert_eq!(ro.violations(c, t, &space.v_max, &space.a_max), 0);
        assert!(ro.violations(c, 0.9 * t, &space.v_max, &space.a_max) > 0);
    }
    // The mirror's cost over the whole population at once (box test vectorised over the
    // candidates) is the per-candidate cost bit for bit, and some candidates do pass
    // through the box.
    let mut batch = vec![0.0; lambda];
    mirror::cost_batch(&space, &ro, &mut batch);
    let mut some_inside = false;
    for (c, &b) in batch.iter().enumerate() {
        let single = mirror::cost(&space, &ro, c);
        assert_eq!(b.to_bits(), single.to_bits(), "candidate {c}");
        let t = ro.duration(c, &space.v_max, &space.a_max);
        let inside = ro.phases(c).filter(|p| p.clone().all(|q| q > 0.25 && q < 0.75)).count();
        some_inside |= inside > 0;
        let viol = ro.violations(c, t, &space.v_max, &space.a_max);
        let expected = t + 1000.0 * inside as f64 / 100.0 + 1000.0 * viol as f64 / 500.0;
        assert!((b - expected).abs() < 1e-9, "candidate {c}: {b} vs {expected}");
    }
    assert!(some_inside, "the test population should touch the box");
}

/// A space that counts the mirror's box in the rollout (positions not kept) gives
/// `count_inside_box`'s counts and the plain rollout's extremes, hence the same costs and
/// the same search, bit for bit — for populations with and without a partial block of 8.
#[test]
fn counting_space_is_the_plain_rollout_bit_for_bit() {
    let (plain, counting) = (mirror::space(), mirror::counting_space());
    for lambda in [50, 8, 17, 3] {
        let pop: Vec<f64> =
            (0..lambda * plain.dim()).map(|i| 1.2 * ((i * 7919 % 1013) as f64 / 506.5 - 1.0)).collect();
        let (a, b) = (plain.rollout(&pop), counting.rollout(&pop));
        assert!(a.has_positions());
        assert_eq!(b.has_positions(), lambda < 8);
        let mut counts = vec![0.0; lambda];
        a.count_inside_box(&[0.5; 5], &[0.25; 5], &mut counts);
        assert_eq!(b.box_counts(), Some(&counts[..]));
        assert!(counts.iter().any(|&c| c > 0.0) || lambda < 8, "some candidate touches the box");
        let (mut ca, mut cb) = (vec![0.0; lambda], vec![0.0; lambda]);
        mirror::cost_batch(&plain, &a, &mut ca);
        mirror::cost_batch(&counting, &b, &mut cb);
        for c in 0..lambda {
            assert_eq!(ca[c].to_bits(), cb[c].to_bits(), "λ {lambda}, candidate {c}");
        }
    }
    let opts = CmaesOptions { popsize: Some(50), max_iterations: 60, seed: 3, ..CmaesOptions::default() };
    let run = |space: &craneplan::planners::vpsto::ViaPointSpace| {
        let cost = |ro: &Rollouts, out: &mut [f64]| mirror::cost_batch(space, ro, out);
        optimize(space, &vec![0.0; space.dim()], opts.clone(), false, cost)
    };
    let (a, b) = (run(&plain), run(&counting));
    assert_eq!((a.x, a.cost.to_bits()), (b.x, b.cost.to_bits()));
}

/// The reference-mirror problem (the public reference's benchmark), one seed, fewer generations than the benchmark.
#[test]
fn reference_mirror_reaches_reference_quality() {
    let space = mirror::space();
    let opts = CmaesOptions {
        popsize: Some(50),
        sigma0: 0.5,
        max_iterations: 600,
        tol_fun: 1e-6,
        seed: 1,
        ..CmaesOptions::default()
    };
    let cost = |ro: &Rollouts, c: usize| mirror::cost(&space, ro, c);
    let batch = |ro: &Rollouts, out: &mut [f64]| mirror::cost_batch(&space, ro, out);
    let a = optimize(&space, &vec![0.0; space.dim()], opts.clone(), false, batch);
    assert!(a.cost < 1.78, "final T {}", a.cost);
    let b = optimize(&space, &vec![0.0; space.dim()], opts, true, per_candidate(cost));
    assert_eq!(a.x, b.x, "parallel, per-candidate evaluation must not change the result");
}

#[test]
fn crane_plan_is_valid_and_deterministic() {
    let model = Model::default_crane();
    let scene = Scene::truck_only();
    let checker = CollisionChecker::new(&model, &scene);
    let goal = GoalSampler::new(&model, &scene, 3).sample().unwrap();
    let settings = VpstoSettings { max_iterations: 40, seed: 5, ..VpstoSettings::default() };
    let r = plan(&model, &checker, &model.start_qa, &goal, &settings);
    assert_eq!(r.via_points.len(), 8);
    assert!(r.duration > 0.0 && r.iterations <= 40);
    assert!((r.trajectory.duration() - r.duration).abs() < 1e-9);
    assert!(r.validation.points >= 1000);
    assert!(r.validation.max_velocity_ratio <= 1.0 + 1e-6, "{:?}", r.validation);
    assert!(r.validation.goal_error < 0.05, "{:?}", r.validation);
    let r2 = plan(&model, &checker, &model.start_qa, &goal, &settings);
    assert_eq!(r.via_points, r2.via_points);
}
