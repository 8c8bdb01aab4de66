//! Inverse kinematics for goal picking, against independent truths: forward kinematics
//! with the grapple at its static equilibrium (round trips), the configurations that
//! generated the targets (preference optimality), random sampling of the workspace
//! (closest points, envelope) and hand-picked targets outside the workspace.

use craneplan::kinematics::ik::{
    self, Closest, IkError, IkOptions, IkSolution, solve_gripper_position, solve_gripper_position_with,
};
use craneplan::kinematics::{self, hanging_configuration};
use craneplan::model::{ActuatedVector, Data, JointVector, Model};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// Accepted goal error (SPEC: within 1 mm).
const GOAL_TOL: f64 = 1e-3;

fn random_qa(rng: &mut impl Rng, model: &Model) -> ActuatedVector {
    model.limits.sample_actuated(rng)
}

/// Gripper point with the grapple hanging at its static equilibrium, computed here from
/// the public kinematics, not from the IK.
fn gripper_at(model: &Model, data: &mut Data, qa: &ActuatedVector) -> Vector3<f64> {
    let q = hanging_configuration(model, qa);
    kinematics::forward_kinematics(model, data, &q);
    kinematics::gripper_position(model, data)
}

fn assert_within_limits(model: &Model, q: &JointVector, what: &str) {
    let (lo, hi) = model.limits.position_bounds(q);
    for i in 0..7 {
        assert!(
            lo[i] - 1e-12 <= q[i] && q[i] <= hi[i] + 1e-12,
            "{what}: q{} = {} outside [{}, {}]",
            i + 1,
            q[i],
            lo[i],
            hi[i]
        );
    }
}

/// Checks a solution independently of the solver's own report.
fn check_solution(model: &Model, data: &mut Data, s: &IkSolution, target: &Vector3<f64>, q7: f64) {
    assert_eq!(s.qa[4], q7, "q7 must be passed through");
    let reached = gripper_at(model, data, &s.qa);
    let err = (reached - target).norm();
    assert!(err <= GOAL_TOL, "target {target:?}: FK of the solution is {err:e} m away");
    assert!((reached - s.gripper).norm() < 1e-9, "reported gripper point differs from FK");
    assert!((s.error - err).abs() < 1e-9);
    assert!(
        (s.q - hanging_configuration(model, &s.qa)).amax() < 1e-12,
        "q is not the equilibrium configuration"
    );
    assert_within_limits(model, &s.q, "solution");
}

/// Normalised distance of q2..q4 from the middle of their limits (the unseeded preference).
fn mid_range_cost(model: &Model, qa: &ActuatedVector) -> f64 {
    let l = &model.limits;
    (1..4)
        .map(|i| {
            let mid = 0.5 * (l.position_lower[i] + l.position_upper[i]);
            ((qa[i] - mid) / (l.position_upper[i] - l.position_lower[i])).powi(2)
        })
        .sum::<f64>()
        * 0.5
}

#[test]
fn round_trip_random_configurations_without_seed() {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(20);
    let mut worst: f64 = 0.0;
    for k in 0..400 {
        let qa = random_qa(&mut rng, &model);
        let target = gripper_at(&model, &mut data, &qa);
        let s = solve_gripper_position(&model, &target, qa[4], None)
            .unwrap_or_else(|e| panic!("#{k}: reachable target {target:?} (from qa {qa:?}) failed: {e}"));
        check_solution(&model, &mut data, &s, &target, qa[4]);
        worst = worst.max(s.error);
        // The preference is honoured: the generating configuration is another solution,
        // so the chosen one must be at least as close to the mid-range posture.
        assert!(
            mid_range_cost(&model, &s.qa) <= mid_range_cost(&model, &qa) + 1e-9,
            "#{k}: solution {:?} is farther from mid-range than the generating {:?}",
            s.qa,
            qa
        );
        // q1 without a seed: the principal azimuth (the gripper is in front of the column
        // here, 0.18 m offset and all).
        assert!(s.qa[0] > -PI - 1e-9 && s.qa[0] <= PI + 1e-9, "#{k}: q1 = {}", s.qa[0]);
    }
    // Converged far beyond the acceptance tolerance for interior targets.
    assert!(worst < 1e-6, "worst error {worst:e} m");
}

#[test]
fn seed_equal_to_the_generating_configuration_is_returned() {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    for k in 0..300 {
        let qa = random_qa(&mut rng, &model);
        let target = gripper_at(&model, &mut data, &qa);
        let s =
            solve_gripper_position(&model, &target, qa[4], Some(&qa)).unwrap_or_else(|e| panic!("#{k}: {e}"));
        check_solution(&model, &mut data, &s, &target, qa[4]);
        let dev = (s.qa - qa).amax();
        assert!(dev < 1e-6, "#{k}: seeded solution {:?} deviates {dev:e} from the seed {:?}", s.qa, qa);
    }
}

#[test]
fn seed_is_preferred_over_mid_range_and_picks_the_q1_turn() {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    // Behind the truck, azimuth just below +pi: q1 = atan2 or atan2 - 2 pi.
    let target = Vector3::new(-5.0_f64, 0.3, 1.0);
    let azimuth = target.y.atan2(target.x);
    let free = solve_gripper_position(&model, &target, 0.0, None).expect("reachable");
    check_solution(&model, &mut data, &free, &target, 0.0);
    assert!((free.qa[0] - azimuth).abs() < 1e-3, "principal turn expected, got {}", free.qa[0]);

    let seed = ActuatedVector::new(-3.5, 0.2, -0.3, 2.0, 0.0);
    let seeded = solve_gripper_position(&model, &target, 0.0, Some(&seed)).expect("reachable");
    check_solution(&model, &mut data, &seeded, &target, 0.0);
    assert!(
        (seeded.qa[0] - (azimuth - 2.0 * PI)).abs() < 1e-3,
        "turn nearest the seed, got {}",
        seeded.qa[0]
    );
    // Closer to the seed in q2..q4 than the mid-range answer, and not the same posture.
    let dist = |qa: &ActuatedVector| (1..4).map(|i| (qa[i] - seed[i]).powi(2)).sum::<f64>();
    assert!(dist(&seeded.qa) < dist(&free.qa), "seeded {:?} vs free {:?}", seeded.qa, free.qa);
    assert!((seeded.qa.fixed_rows::<3>(1) - free.qa.fixed_rows::<3>(1)).amax() > 0.05);
}

fn closest_of(err: &IkError) -> Closest {
    *err.closest().unwrap_or_else(|| panic!("no closest point in {err:?}"))
}

/// The closest point reported for an unreachable target is reachable, inside the limits,
/// and no random configuration comes closer.
fn check_closest(model: &Model, data: &mut Data, target: &Vector3<f64>, c: &Closest, samples: usize) {
    let reached = gripper_at(model, data, &c.qa);
    assert!((reached - c.position).norm() < 1e-9, "closest point is not reached by its qa");
    assert!(((c.position - target).norm() - c.distance).abs() < 1e-9);
    assert_within_limits(model, &hanging_configuration(model, &c.qa), "closest");
    let mut rng = ChaCha8Rng::seed_from_u64(22);
    for _ in 0..samples {
        let mut qa = random_qa(&mut rng, model);
        qa[4] = c.qa[4];
        let d = (gripper_at(model, data, &qa) - target).norm();
        assert!(
            d >= c.distance - 1e-6,
            "random {qa:?} is {d} m away, closer than the reported {}",
            c.distance
        );
    }
}

#[test]
fn beyond_maximum_reach() {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    let target = Vector3::new(9.0, 7.0, 2.0);
    let err = solve_gripper_position(&model, &target, 0.5, None).expect_err("out of reach");
    let IkError::BeyondReach { radius, max_reach, closest } = err.clone() else {
        panic!("expected BeyondReach, got {err:?}");
    };
    assert!((radius - target.xy().norm()).abs() < 1e-12);
    assert!((7.5..8.5).contains(&max_reach), "max reach {max_reach}");
    // The closest point is on the line towards the target, at the rim of the workspace.
    assert!(closest.position.xy().norm() > 7.5);
    assert!((closest.position.y.atan2(closest.position.x) - target.y.atan2(target.x)).abs() < 1e-3);
    check_closest(&model, &mut data, &target, &closest, 2000);
    let msg = err.to_string();
    for part in ["11.402 m from the slewing axis", "maximum reach", &format!("{max_reach:.3}"), "m away"] {
        assert!(msg.contains(part), "message {msg:?} lacks {part:?}");
    }
}

#[test]
fn above_the_highest_reachable_height() {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    let target = Vector3::new(1.0, -1.0, 13.0);
    let err = solve_gripper_position(&model, &target, 0.0, None).expect_err("too high");
    let IkError::TooHigh { height, max_height, closest } = err.clone() else {
        panic!("expected TooHigh, got {err:?}");
    };
    assert_eq!(height, 13.0);
    assert!((10.0..12.0).contains(&max_height), "max height {max_height}");
    assert!((closest.position.z - max_height).abs() < 0.05, "closest {closest:?}");
    check_closest(&model, &mut data, &target, &closest, 2000);
    let msg = err.to_string();
    assert!(msg.contains("13.000 m is above the highest reachable gripper height"), "{msg}");
}

#[test]
fn below_the_lowest_reachable_height() {
    let model = Model::default_crane();
    let err = solve_gripper_position(&model, &Vector3::new(4.0, 0.0, -4.0), 0.0, None).expect_err("too low");
    assert!(matches!(err, IkError::TooLow { .. }), "{err:?}");
    assert!(err.to_string().contains("below the lowest reachable gripper height"), "{err}");
}

#[test]
fn too_close_to_the_slewing_column() {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    let target = Vector3::new(0.2, 0.1, 3.5);
    let err = solve_gripper_position(&model, &target, 0.0, None).expect_err("too close");
    let IkError::TooCloseToColumn { radius, closest_radius, closest } = err.clone() else {
        panic!("expected TooCloseToColumn, got {err:?}");
    };
    assert!((radius - target.xy().norm()).abs() < 1e-12);
    assert!(closest_radius > radius + 0.5, "{closest_radius}");
    check_closest(&model, &mut data, &target, &closest, 2000);
    assert!(err.to_string().contains("too close to the slewing column"), "{err}");
}

#[test]
fn unreachable_for_another_reason_reports_the_closest_point() {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    // Within the maximum reach and below the maximum height, but not both at once.
    let target = Vector3::new(7.5, 0.0, 9.0);
    let err = solve_gripper_position(&model, &target, 1.0, None).expect_err("out of reach");
    let IkError::Unreachable { target: t, closest } = err.clone() else {
        panic!("expected Unreachable, got {err:?}");
    };
    assert_eq!(t, target);
    assert!(closest.distance > 0.5, "{closest:?}");
    check_closest(&model, &mut data, &target, &closest, 3000);
    let msg = err.to_string();
    assert!(msg.contains("closest reachable gripper position is (") && msg.contains("m away"), "{msg}");
}

#[test]
fn huge_and_axis_targets_do_not_break_the_solver() {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    let err = solve_gripper_position(&model, &Vector3::new(1e12, -3e11, 5.0), 0.0, None).expect_err("far");
    assert!(matches!(err, IkError::BeyondReach { .. }), "{err:?}");
    assert!(closest_of(&err).position.iter().all(|v| v.is_finite()));
    for z in [-0.5, 1.0, 2.0, 4.0, 6.0, 9.0] {
        let target = Vector3::new(0.0, 0.0, z);
        match solve_gripper_position(&model, &target, 0.0, None) {
            Ok(s) => check_solution(&model, &mut data, &s, &target, 0.0),
            Err(e) => check_closest(&model, &mut data, &target, &closest_of(&e), 300),
        }
    }
}

#[test]
fn invalid_inputs_are_named() {
    let model = Model::default_crane();
    let ok = Vector3::new(5.0, 0.0, 1.0);
    for (k, name) in ["target x", "target y", "target z"].into_iter().enumerate() {
        let mut t = ok;
        t[k] = f64::NAN;
        let err = solve_gripper_position(&model, &t, 0.0, None).expect_err("NaN");
        assert!(matches!(err, IkError::NonFinite { input, .. } if input == name), "{err:?}");
        assert!(err.to_string().starts_with(name), "{err}");
    }
    let err = solve_gripper_position(&model, &ok, f64::INFINITY, None).expect_err("inf");
    assert!(matches!(err, IkError::NonFinite { input: "q7", .. }), "{err:?}");
    let seed = ActuatedVector::new(0.0, 0.5, f64::NAN, 1.0, 0.0);
    let err = solve_gripper_position(&model, &ok, 0.0, Some(&seed)).expect_err("seed NaN");
    assert!(matches!(err, IkError::NonFinite { input: "seed q3", .. }), "{err:?}");

    let err = solve_gripper_position(&model, &ok, 13.0, None).expect_err("q7 range");
    let IkError::Q7OutOfRange { lower, upper, .. } = err else { panic!("{err:?}") };
    assert_eq!((lower, upper), (model.limits.position_lower[6], model.limits.position_upper[6]));
    let msg = err.to_string();
    assert!(msg.contains("13.0000") && msg.contains("[-12.5664, 12.5664]"), "{msg}");

    let err =
        solve_gripper_position_with(&model, &ok, 0.0, None, &IkOptions { tolerance: 0.0 }).expect_err("tol");
    assert!(matches!(err, IkError::InvalidTolerance { .. }), "{err:?}");
}

#[test]
fn deterministic_bit_identical_results() {
    let model = Model::default_crane();
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    let mut data = Data::new(&model);
    let targets: Vec<(Vector3<f64>, f64)> = (0..20)
        .map(|_| {
            let qa = random_qa(&mut rng, &model);
            (gripper_at(&model, &mut data, &qa), qa[4])
        })
        .chain([(Vector3::new(7.5, 0.0, 9.0), 0.3), (Vector3::new(9.0, 7.0, 2.0), 0.0)])
        .collect();
    let seed = model.start_qa;
    let run = || -> Vec<String> {
        targets
            .iter()
            .flat_map(|(t, q7)| {
                [None, Some(&seed)].map(|s| match solve_gripper_position(&model, t, *q7, s) {
                    Ok(sol) => format!("{:?}", (sol.qa.map(f64::to_bits), sol.q.map(f64::to_bits))),
                    Err(e) => format!("{e:?}"),
                })
            })
            .collect()
    };
    let first = run();
    let second = run();
    assert_eq!(first, second);
    // Independent of what was solved before (no hidden state): reversed order.
    let (t, q7) = targets[3];
    let again = solve_gripper_position(&model, &t, q7, None).expect("reachable");
    assert_eq!(format!("{:?}", (again.qa.map(f64::to_bits), again.q.map(f64::to_bits))), first[6]);
}

#[test]
fn envelope_bounds_every_sampled_gripper_position() {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    let env = ik::workspace_envelope(&model, 0.7);
    let mut rng = ChaCha8Rng::seed_from_u64(24);
    let (mut r_max, mut z_max, mut z_min) = (0.0f64, f64::NEG_INFINITY, f64::INFINITY);
    for _ in 0..3000 {
        let mut qa = random_qa(&mut rng, &model);
        qa[4] = 0.7;
        let p = gripper_at(&model, &mut data, &qa);
        r_max = r_max.max(p.xy().norm());
        z_max = z_max.max(p.z);
        z_min = z_min.min(p.z);
    }
    assert!(r_max <= env.max_reach + 1e-9 && env.max_reach - r_max < 0.5, "{env:?} vs sampled {r_max}");
    assert!(z_max <= env.max_height + 1e-9 && env.max_height - z_max < 0.5, "{env:?} vs sampled {z_max}");
    assert!(z_min >= env.min_height - 1e-9 && z_min - env.min_height < 0.5, "{env:?} vs sampled {z_min}");
    // The maximum reach is attained: 2 mm inside it some height is reachable (the height
    // of the farthest point is not known here, so scan in 5 cm steps).
    let reachable = (0..120).any(|k| {
        let p = Vector3::new(0.0, env.max_reach - 2e-3, 1.0 + 0.05 * k as f64);
        solve_gripper_position(&model, &p, 0.7, None).is_ok()
    });
    assert!(reachable, "no point 2 mm inside the maximum reach {} is reachable", env.max_reach);
}

#[test]
fn q1_limit_turns_are_handled() {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    let q1_max = model.limits.position_upper[0];
    let seed = ActuatedVector::new(q1_max, 0.6, 0.4, 1.0, 0.0);
    // Azimuths just inside and just beyond the q1 limit, seen from a seed at the limit.
    for delta in [-1e-3, -1e-5, 0.0, 1e-5, 1e-3] {
        for q7 in [0.0, 1.5, -2.5] {
            let azimuth = q1_max + delta;
            let target = Vector3::new(5.0 * azimuth.cos(), 5.0 * azimuth.sin(), 1.5);
            let s = solve_gripper_position(&model, &target, q7, Some(&seed))
                .unwrap_or_else(|e| panic!("azimuth {azimuth}, q7 {q7}: {e}"));
            check_solution(&model, &mut data, &s, &target, q7);
        }
    }
}

/// The fact the solver's speed rests on (module docs of `ik`): the equilibrium's deviation
/// from the plumb pose depends on q7 alone, not on the boom posture or the slew angle.
#[test]
fn equilibrium_deviation_from_plumb_depends_on_q7_only() {
    let model = Model::default_crane();
    let mut rng = ChaCha8Rng::seed_from_u64(25);
    for q7 in [-7.0, 0.0, 1.0, 2.5] {
        let deviation = |qa: &ActuatedVector| {
            let eq = kinematics::hanging_equilibrium(&model, qa);
            (eq.q5 - (std::f64::consts::FRAC_PI_2 - qa[1] - qa[2]), eq.q6 - std::f64::consts::FRAC_PI_2)
        };
        let mut reference = None;
        for _ in 0..20 {
            let mut qa = random_qa(&mut rng, &model);
            qa[4] = q7;
            let d = deviation(&qa);
            let r = *reference.get_or_insert(d);
            assert!((d.0 - r.0).abs() < 1e-9 && (d.1 - r.1).abs() < 1e-9, "q7 {q7}: {d:?} vs {r:?}");
        }
    }
}
