//! Kinematics against independent truths: the DH table (eq. 4.2–4.3) evaluated directly,
//! finite differences, and the plumb-hanging facts of SPEC §1.

use craneplan::kinematics::{self, hanging_equilibrium};
use craneplan::model::{Data, JointVector, Model, assemble};
use nalgebra::{Matrix4, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::{FRAC_PI_2, PI};

/// `Rz(θ) Tz(d) Tx(a) Rx(α)` as a homogeneous matrix (eq. 4.2).
fn dh(theta: f64, d: f64, a: f64, alpha: f64) -> Matrix4<f64> {
    let (st, ct) = theta.sin_cos();
    let (sa, ca) = alpha.sin_cos();
    Matrix4::new(
        ct,
        -st * ca,
        st * sa,
        a * ct,
        st,
        ct * ca,
        -ct * sa,
        a * st,
        0.0,
        sa,
        ca,
        d,
        0.0,
        0.0,
        0.0,
        1.0,
    )
}

/// World transforms of DH frames 0..12 straight from Table 4.1 and eq. (4.3).
fn dh_reference(q: &JointVector) -> Vec<Matrix4<f64>> {
    let rows = [
        (q[0], 2.425, 0.180, FRAC_PI_2),
        (q[1], 0.0, 3.493, 0.0),
        (q[2], 0.0, -0.393, FRAC_PI_2),
        (0.0, q[3], 0.0, 0.0),
        (0.0, q[3], 0.0, -FRAC_PI_2),
        (q[4], 0.0, -0.213, -FRAC_PI_2),
        (q[5], 0.0, 0.0, -FRAC_PI_2),
        (q[6], 0.578, 0.0, 0.0),
        (-FRAC_PI_2, 0.0, 0.340, FRAC_PI_2),
        (FRAC_PI_2, 0.0, 0.857, 0.0),
        (FRAC_PI_2, 0.0, 0.325, FRAC_PI_2),
        (FRAC_PI_2, 0.0, 0.857, 0.0),
    ];
    let mut base = Matrix4::identity();
    base[(2, 3)] = 1.66;
    let mut frames = vec![base];
    for (j, &(t, d, a, al)) in rows.iter().enumerate() {
        let j = j + 1;
        let parent = if j == 11 { frames[8] } else { frames[j - 1] };
        frames.push(parent * dh(t, d, a, al));
    }
    frames
}

fn random_q(rng: &mut impl Rng, model: &Model) -> JointVector {
    let l = &model.limits;
    let mut q = JointVector::from_fn(|i, _| rng.random_range(l.position_lower[i]..l.position_upper[i]));
    q[4] = rng.random_range(-PI..PI);
    q
}

#[test]
fn urdf_chain_equals_dh_table_for_1000_random_configurations() {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut worst: f64 = 0.0;
    for _ in 0..1000 {
        let q = random_q(&mut rng, &model);
        let frames = kinematics::dh_frames(&model, &mut data, &q);
        let reference = dh_reference(&q);
        for (k, (f, r)) in frames.iter().zip(&reference).enumerate() {
            let rot_err = (f.rot - r.fixed_view::<3, 3>(0, 0)).abs().max();
            let pos_err = (f.trans - r.fixed_view::<3, 1>(0, 3)).abs().max();
            assert!(
                rot_err < 1e-9 && pos_err < 1e-9,
                "frame {k} differs at q = {q:?}: rot {rot_err:e}, pos {pos_err:e}"
            );
            worst = worst.max(rot_err).max(pos_err);
        }
    }
    eprintln!("worst DH deviation {worst:e}");
}

#[test]
fn gripper_jacobian_matches_central_differences() {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let h = 1e-6;
    for _ in 0..200 {
        let q = random_q(&mut rng, &model);
        kinematics::forward_kinematics(&model, &mut data, &q);
        let jac = kinematics::gripper_jacobian(&model, &data);
        for j in 0..7 {
            let mut qp = q;
            let mut qm = q;
            qp[j] += h;
            qm[j] -= h;
            kinematics::forward_kinematics(&model, &mut data, &qp);
            let pp = kinematics::gripper_position(&model, &data);
            kinematics::forward_kinematics(&model, &mut data, &qm);
            let pm = kinematics::gripper_position(&model, &data);
            let fd = (pp - pm) / (2.0 * h);
            let err = (fd - jac.column(j)).norm();
            assert!(err < 1e-7 * (1.0 + fd.norm()), "column q{} off by {err:e} at {q:?}", j + 1);
        }
    }
}

#[test]
fn plumb_pose_points_frame_8_down_and_equilibrium_is_within_one_degree() {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..100 {
        let qa = model.limits.sample_actuated(&mut rng);
        let plumb = assemble(&qa, FRAC_PI_2 - qa[1] - qa[2], FRAC_PI_2);
        let frames = kinematics::dh_frames(&model, &mut data, &plumb);
        let z8 = frames[8].rot.column(2).into_owned();
        assert!((z8 - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-9, "frame 8 z-axis {z8:?} at plumb pose");

        let eq = hanging_equilibrium(&model, &qa);
        assert!(eq.residual < 1e-8, "equilibrium did not converge: {eq:?}");
        let dev = (eq.q5 - plumb[4]).abs().max((eq.q6 - plumb[5]).abs());
        // SPEC §1 says "less than 1°"; with the shipped jaw geometry (hinges 0.340 / 0.325 m off
        // centre, jaws 63.56 / 61.03 kg) q6 reaches 1.05° at q7 = ±90° (docs/DECISIONS.md).
        assert!(dev < 1.1f64.to_radians(), "equilibrium {eq:?} is {dev} rad off the plumb pose");
        assert!(dev > 1e-4, "the off-axis centres of mass must move the equilibrium off plumb");
        // A minimum, not a maximum: grapple below the suspension point.
        let q = assemble(&qa, eq.q5, eq.q6);
        let frames = kinematics::dh_frames(&model, &mut data, &q);
        assert!(frames[8].trans.z < frames[6].trans.z);
    }
}
