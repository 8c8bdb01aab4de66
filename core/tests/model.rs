//! The loaded model against SPEC §1's tables, and clear errors for broken descriptions.

use craneplan::model::{DEFAULT_PARAMS, DEFAULT_URDF, JointKind, Model, ModelError};

#[test]
fn shipped_crane_has_the_spec_masses_joints_and_limits() {
    let m = Model::default_crane();
    // 8 tree joints (the second telescope stage mimics q4) drive 7 coordinates.
    assert_eq!(m.bodies.len(), 8);
    let coords: Vec<usize> = m.bodies.iter().map(|b| b.coord).collect();
    assert_eq!(coords, [0, 1, 2, 3, 3, 4, 5, 6]);
    assert_eq!(m.bodies.iter().filter(|b| b.kind == JointKind::Prismatic).count(), 2);
    // SPEC §1 masses, summed independently of the loader.
    let spec = [515.49, 150.0, 150.0, 407.67, 275.94, 128.16, 95.83, 15.0, 55.0, 67.61, 63.56, 61.03];
    let total: f64 = m.bodies.iter().map(|b| b.inertia.mass).sum();
    assert!((total - spec.iter().sum::<f64>()).abs() < 1e-9, "total mass {total}");
    // The grapple body carries K8 and both jaws.
    assert!((m.bodies[7].inertia.mass - (67.61 + 63.56 + 61.03)).abs() < 1e-9);
    assert_eq!(m.sampling_time, 0.1);
    assert_eq!(m.gravity.z, -9.81);
    assert_eq!(m.viscous_friction[4], 15.0);
    assert_eq!(m.viscous_friction[5], 20.0);
    assert_eq!(m.limits.velocity[1], 0.24);
    assert_eq!(m.limits.acceleration[4], 6.0);
    assert_eq!(m.collision_bodies.iter().filter(|c| !c.only_with_log).count(), 3);
}

#[test]
fn broken_descriptions_give_errors_naming_the_problem() {
    let params_err =
        |from: &str, to: &str| match Model::from_strings(DEFAULT_URDF, &DEFAULT_PARAMS.replace(from, to)) {
            Err(ModelError::Params(msg)) => msg,
            other => panic!("expected a parameter error for '{to}', got {other:?}"),
        };
    assert!(params_err("sampling_time = 0.1", "sampling_time = 0").contains("sampling_time"));
    assert!(params_err("sampling_time = 0.1", "sampling_time = nan").contains("sampling_time"));
    assert!(params_err("gravity = 9.81", "gravity = 9.81\nbogus = 1").contains("bogus"));
    assert!(params_err("velocity = [0.76,", "velocity = [-0.76,").contains("velocity"));
    assert!(params_err("frame = \"K8\"", "frame = \"K99\"").contains("K99"));

    let urdf_err = |urdf: &str| match Model::from_strings(urdf, DEFAULT_PARAMS) {
        Err(ModelError::Urdf(msg)) => msg,
        other => panic!("expected a URDF error, got {other:?}"),
    };
    let truncated = &DEFAULT_URDF[..DEFAULT_URDF.len() / 2];
    assert!(!urdf_err(truncated).is_empty());
    assert!(urdf_err(&DEFAULT_URDF.replace("<link name=\"K12\">", "<link name=\"K12x\">")).contains("K12"));
    assert!(
        urdf_err(&DEFAULT_URDF.replace("name=\"q3\" type=\"revolute\"", "name=\"q3\" type=\"floating\""))
            .contains("q3")
    );
}
