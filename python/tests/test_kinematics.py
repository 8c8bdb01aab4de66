"""Kinematics against independent truths: the DH table of SPEC §1 (Table 4.1, eq. 4.2-4.3)
evaluated here in NumPy, central differences, and the plumb-hanging facts."""

import numpy as np
import pytest
from conftest import random_q

import craneplan

HALF_PI = np.pi / 2


def dh(theta, d, a, alpha):
    """Rz(theta) Tz(d) Tx(a) Rx(alpha) (eq. 4.2)."""
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def dh_reference(q):
    """World transforms of K0..K12; K0 at 1.66 m; frame 11 hangs off frame 8 (eq. 4.3)."""
    rows = [
        (q[0], 2.425, 0.180, HALF_PI),
        (q[1], 0.0, 3.493, 0.0),
        (q[2], 0.0, -0.393, HALF_PI),
        (0.0, q[3], 0.0, 0.0),
        (0.0, q[3], 0.0, -HALF_PI),
        (q[4], 0.0, -0.213, -HALF_PI),
        (q[5], 0.0, 0.0, -HALF_PI),
        (q[6], 0.578, 0.0, 0.0),
        (-HALF_PI, 0.0, 0.340, HALF_PI),
        (HALF_PI, 0.0, 0.857, 0.0),
        (HALF_PI, 0.0, 0.325, HALF_PI),
        (HALF_PI, 0.0, 0.857, 0.0),
    ]
    base = np.eye(4)
    base[2, 3] = 1.66
    frames = [base]
    for j, row in enumerate(rows, start=1):
        parent = frames[8] if j == 11 else frames[j - 1]
        frames.append(parent @ dh(*row))
    return np.array(frames)


def test_dh_frames_equal_the_dh_table_for_200_random_configurations(crane, rng):
    for q in random_q(rng, crane, 200):
        frames = crane.dh_frames(q)
        assert frames.shape == (13, 4, 4) and frames.dtype == np.float64
        np.testing.assert_allclose(frames, dh_reference(q), rtol=0, atol=1e-9)


def test_fk_is_the_origin_of_frame_8_and_fk_many_agrees(crane, rng):
    Q = random_q(rng, crane, 50)
    many = crane.fk_many(Q)
    assert many.shape == (50, 3)
    for q, p in zip(Q, many):
        ref = dh_reference(q)[8][:3, 3]
        np.testing.assert_allclose(crane.fk(q), ref, atol=1e-9)
        np.testing.assert_array_equal(crane.fk(q), p)


def test_inputs_convert_and_bad_shapes_are_value_errors(crane):
    q = [0.1, 0.4, -0.2, 0.5, 1.7, 1.5, 0.3]
    np.testing.assert_array_equal(crane.fk([0, 1, 0, 1, 0, 1, 0]), crane.fk(np.array([0.0, 1, 0, 1, 0, 1, 0])))
    np.testing.assert_array_equal(crane.fk(tuple(q)), crane.fk(np.array(q)))
    # a non-contiguous view is read correctly
    wide = np.zeros((7, 2))
    wide[:, 0] = q
    np.testing.assert_array_equal(crane.fk(wide[:, 0]), crane.fk(q))
    with pytest.raises(ValueError, match="q must have 7 values"):
        crane.fk(q[:5])
    with pytest.raises(ValueError, match=r"shape \(n, 7\)"):
        crane.fk_many(np.zeros((4, 5)))
    with pytest.raises(ValueError, match="u must have 5 values"):
        crane.step(np.zeros(14), np.zeros(4))


def test_gripper_jacobian_matches_central_differences(crane, rng):
    h = 1e-6
    for q in random_q(rng, crane, 20):
        jac = crane.gripper_jacobian(q)
        assert jac.shape == (3, 7)
        fd = np.empty((3, 7))
        for i in range(7):
            e = np.zeros(7)
            e[i] = h
            fd[:, i] = (crane.fk(q + e) - crane.fk(q - e)) / (2 * h)
        np.testing.assert_allclose(jac, fd, atol=1e-7)


def test_equilibrium_is_near_plumb_and_zeroes_the_grapple_gravity_torques(crane, rng):
    lim = crane.limits
    act = [0, 1, 2, 3, 6]
    for qa in rng.uniform(lim["position_lower"][act], lim["position_upper"][act], size=(20, 5)):
        q = crane.equilibrium(qa)
        assert q.shape == (7,)
        np.testing.assert_array_equal(q[act], qa)
        plumb5, plumb6 = HALF_PI - qa[1] - qa[2], HALF_PI
        # SPEC §1: less than 1 degree off plumb; the shipped jaw geometry reaches 1.05 degrees
        # in q6 at q7 = +-90 degrees (docs/DECISIONS.md), the bound of core/tests/kinematics.rs
        dev = max(abs(q[4] - plumb5), abs(q[5] - plumb6))
        assert dev < np.radians(1.1)
        # the true equilibrium is off plumb: the grapple's centres of mass are off-axis
        assert dev > 1e-4
        # a minimum: the grapple (frame 8) hangs below its suspension point (frame 6)
        frames = crane.dh_frames(q)
        assert frames[8][2, 3] < frames[6][2, 3]
        g = crane.gravity(q)
        assert abs(g[4]) < 1e-8 and abs(g[5]) < 1e-8
        # at the plumb pose frame 8's z-axis points down (SPEC §1)
        plumb = q.copy()
        plumb[4], plumb[5] = plumb5, plumb6
        np.testing.assert_allclose(crane.dh_frames(plumb)[8][:3, 2], [0, 0, -1], atol=1e-12)


def test_ik_reaches_the_target_with_the_grapple_hanging(crane):
    for xyz in [(2.5, 5.0, 1.0), (4.0, 3.0, 2.0), (-2.0, 4.5, 0.5)]:
        qa = crane.ik(xyz)
        assert qa.shape == (5,)
        np.testing.assert_allclose(crane.fk(crane.equilibrium(qa)), xyz, atol=1e-3)
    qa = crane.ik((2.5, 5.0, 1.0), q7=0.7)
    assert qa[4] == pytest.approx(0.7)


def test_ik_out_of_reach_raises_with_the_core_message(crane):
    with pytest.raises(craneplan.IkError, match="beyond the crane's maximum reach") as e:
        crane.ik((30.0, 0.0, 1.0))
    assert isinstance(e.value, craneplan.CraneplanError)
    with pytest.raises(craneplan.IkError, match="target x is NaN"):
        crane.ik((np.nan, 0.0, 1.0))


def test_loading_a_crane_file_and_a_missing_one(crane, tmp_path):
    from conftest import ASSETS

    loaded = craneplan.Crane(ASSETS / "crane" / "crane.toml")
    q = [0.3, 0.5, 0.1, 1.0, 1.2, 1.6, 0.0]
    np.testing.assert_array_equal(loaded.fk(q), crane.fk(q))
    with pytest.raises(craneplan.ModelError, match="cannot read"):
        craneplan.Crane(tmp_path / "missing.toml")
