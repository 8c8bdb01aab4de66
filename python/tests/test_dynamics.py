"""Dynamics against Pinocchio (PyPI `pin`, loading the shipped URDF) and the thesis'
equations (4.9)-(4.10) written out here from Pinocchio's D and bias.

The map from natural coordinates to Pinocchio's joints comes from the repository's own
cross-check script (tests/pinocchio/crosscheck.py), which rebuilds it from crane.toml
and the URDF's <mimic> tags without craneplan's model code."""

import sys
import tomllib

import numpy as np
import pinocchio as pin
import pytest
from conftest import ASSETS, REPO, random_q

sys.path.insert(0, str(REPO / "tests" / "pinocchio"))
import crosscheck  # noqa: E402

URDF = ASSETS / "crane" / "crane.urdf"
PARAMS = ASSETS / "crane" / "crane.toml"
ACT, NA_ = [0, 1, 2, 3, 6], [4, 5]
# Viscous friction of q5, q6 (SPEC §1), N m s/rad.
MU = np.array([15.0, 20.0])


@pytest.fixture(scope="module")
def reference():
    with open(PARAMS, "rb") as f:
        names = list(tomllib.load(f)["joints"])
    tree = pin.buildModelFromUrdf(str(URDF), mimic=False)
    G = crosscheck.coordinate_map(tree, names, crosscheck.mimic_table(str(URDF)))

    def dyn(q, qd):
        data = tree.createData()
        D = G.T @ crosscheck.full_mass_matrix(tree, data, G @ q) @ G
        h = G.T @ pin.nonLinearEffects(tree, data, G @ q, G @ qd)
        g = G.T @ pin.computeGeneralizedGravity(tree, data, G @ q)
        return D, h, g

    return dyn


def rel(a, b):
    return np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300)


def states(rng, crane, n):
    q = random_q(rng, crane, n)
    qd = rng.uniform(-2.0, 2.0, size=(n, 7)) * crane.limits["velocity"]
    return q, qd


def test_mass_matrix_bias_and_gravity_match_pinocchio(crane, rng, reference):
    q, qd = states(rng, crane, 50)
    for qi, qdi in zip(q, qd):
        D, h, g = reference(qi, qdi)
        ours = crane.mass_matrix(qi)
        assert ours.shape == (7, 7)
        assert rel(ours, D) < 1e-8
        assert rel(crane.bias(qi, qdi), h) < 1e-8
        assert rel(crane.gravity(qi), g) < 1e-8


def test_step_is_equation_4_10_with_the_free_joints_of_4_9(crane, rng, reference):
    ts = crane.sampling_time
    assert ts == pytest.approx(0.1)
    q, qd = states(rng, crane, 20)
    for qi, qdi in zip(q, qd):
        u = rng.uniform(-1.0, 1.0, 5) * crane.limits["acceleration"]
        D, h, _ = reference(qi, qdi)
        # (4.9): D_na qdd_na = -(D_naa u + h_na + F qd_na)
        rhs = D[np.ix_(NA_, ACT)] @ u + h[NA_] + MU * qdi[NA_]
        qdd = np.zeros(7)
        qdd[ACT] = u
        qdd[NA_] = -np.linalg.solve(D[np.ix_(NA_, NA_)], rhs)
        expected = np.concatenate([qi + qdi * ts + 0.5 * qdd * ts**2, qdi + qdd * ts])
        nxt = crane.step(np.concatenate([qi, qdi]), u)
        assert nxt.shape == (14,)
        np.testing.assert_allclose(nxt, expected, rtol=1e-9, atol=1e-10)


def test_rollout_repeats_step(crane, rng):
    x0 = np.concatenate([crane.equilibrium(crane.start_qa), np.zeros(7)])
    U = rng.uniform(-0.3, 0.3, size=(30, 5))
    X = crane.rollout(x0, U)
    assert X.shape == (31, 14)
    x = x0
    for k, u in enumerate(U):
        x = crane.step(x, u)
        np.testing.assert_array_equal(X[k + 1], x)


def test_grapple_at_equilibrium_stays_at_rest(crane):
    q = crane.equilibrium([0.4, 0.6, 0.2, 1.0, 0.5])
    x = np.concatenate([q, np.zeros(7)])
    X = crane.rollout(x, np.zeros((50, 5)))
    np.testing.assert_allclose(X[-1], x, atol=1e-9)
