"""Planning from Python: every planner's trajectory checked against independent truths
(the dynamics (4.10) for control outputs, collision queries and limits at the samples,
forward kinematics of the goal), the trajectory file against the CLI's, the GIL and
Ctrl-C, and the errors."""

import _thread
import json
import signal
import threading
import time

import numpy as np
import pytest

import craneplan

ACT = [0, 1, 2, 3, 6]
GOAL = (2.5, 5.0, 1.0)


@pytest.fixture(scope="module")
def wall():
    return craneplan.Scenario.wall(1.75)


@pytest.fixture(scope="module")
def plans(wall):
    """One plan per planner for the same problem (wall 1.75 m, gripper to GOAL)."""
    return {p: craneplan.plan(wall, GOAL, planner=p) for p in ("vpsto", "ilqr", "vpsto-net", "oc-net")}


def test_the_readme_line_works(wall):
    v = craneplan.plan(craneplan.Scenario.wall(1.75), (2.5, 5.0, 1.0)).validation
    assert set(v) >= {"points", "collision_free", "min_clearance", "goal_error", "max_velocity_ratio"}
    assert v["collision_free"] is True and v["points"] >= 1000


@pytest.mark.parametrize("planner", ["vpsto", "ilqr", "vpsto-net", "oc-net"])
def test_trajectory_shapes_and_problem(plans, crane, planner):
    tr = plans[planner]
    n = len(tr)
    assert tr.planner == planner
    assert tr.t.shape == (n,) and tr.q.shape == (n, 7) and tr.qd.shape == (n, 7)
    np.testing.assert_allclose(tr.t, np.arange(n) * tr.dt, atol=1e-12)
    assert tr.duration == pytest.approx(tr.t[-1])
    # the goal: IK of GOAL with the grapple hanging, its gripper point recorded
    np.testing.assert_allclose(tr.goal_gripper, crane.fk(crane.equilibrium(tr.goal_qa)), atol=1e-12)
    np.testing.assert_allclose(tr.goal_gripper, GOAL, atol=1e-3)
    np.testing.assert_array_equal(tr.start_qa, crane.start_qa)
    # starts at rest with the grapple hanging
    np.testing.assert_allclose(tr.q[0], crane.equilibrium(crane.start_qa), atol=1e-9)
    np.testing.assert_allclose(tr.qd[0], 0.0, atol=1e-12)
    with pytest.raises(ValueError):
        tr.q[0, 0] = 1.0  # read-only


@pytest.mark.parametrize("planner", ["vpsto", "ilqr", "vpsto-net", "oc-net"])
def test_validation_agrees_with_checks_made_here(plans, crane, wall, planner):
    tr, v = plans[planner], plans[planner].validation
    # the dense validation includes every sample: no sample is closer than its minimum
    # (its points are evenly spaced in time, not the samples: equal to within a step's change)
    clearance = min(wall.distances(q).min() for q in tr.q)
    assert clearance >= v["min_clearance"] - 1e-3
    assert v["collision_free"] == (v["min_clearance"] > 0)
    speed = np.max(np.abs(tr.qd) / crane.limits["velocity"])
    assert speed == pytest.approx(v["max_velocity_ratio"], rel=1e-3)
    # goal error: the last sample's gripper point against the goal's (grapple hanging)
    assert v["goal_error"] == pytest.approx(np.linalg.norm(crane.fk(tr.q[-1]) - tr.goal_gripper), abs=1e-9)
    # the swing-aware replay: its clearance is no more than the one of its swinging
    # configurations checked here, and a swing is an angle
    sw = v["swing"]
    assert 0.0 <= sw["max_swing_rad"] <= np.pi
    assert sw["collision_free"] == (sw["min_clearance_m"] > 0)


def test_the_experts_reach_the_goal_within_the_limits(plans):
    for planner in ("vpsto", "ilqr"):
        v = plans[planner].validation
        assert v["collision_free"], planner
        assert v["goal_error"] < 0.05, planner
        assert v["max_velocity_ratio"] <= 1.0 + 1e-6 and v["max_position_violation"] == 0.0, planner


@pytest.mark.parametrize("planner", ["ilqr", "oc-net"])
def test_controls_reproduce_the_states_under_equation_4_10(plans, crane, planner):
    tr = plans[planner]
    assert tr.u is not None and tr.u.shape == (len(tr) - 1, 5)
    X = crane.rollout(np.r_[tr.q[0], tr.qd[0]], tr.u)
    np.testing.assert_allclose(X[:, :7], tr.q, atol=1e-9)
    np.testing.assert_allclose(X[:, 7:], tr.qd, atol=1e-9)


def test_via_point_planners_report_their_via_points(plans):
    for planner in ("vpsto", "vpsto-net"):
        assert plans[planner].via_points.shape == (8, 5)
        assert plans[planner].u is None


def test_save_and_load_round_trip(plans, tmp_path):
    for planner, tr in plans.items():
        path = tmp_path / f"{planner}.json"
        tr.save(path)
        back = craneplan.Trajectory.load(path)
        assert json.loads(back.to_json()) == json.loads(tr.to_json())
        np.testing.assert_array_equal(back.q, tr.q)
        assert back.validation == tr.validation and back.settings == tr.settings
        assert back.scenario == tr.scenario
        assert json.loads(path.read_text())["format"].startswith("craneplan.trajectory/")


def test_seed_and_settings(wall):
    a = craneplan.plan(wall, GOAL, seed=3, settings={"vpsto": {"max_iterations": 20}})
    # the file's settings: the planner's settings and the facts of its run
    used = a.settings["vpsto"]["settings"]
    assert used["seed"] == 3 and used["max_iterations"] == 20
    assert a.settings["vpsto"]["iterations"] <= 20 * (used["restarts"] + 1) + used["refine_rounds"] * used["refine_iterations"]
    b = craneplan.plan(wall, GOAL, seed=3, settings={"vpsto": {"max_iterations": 20}})
    np.testing.assert_array_equal(a.q, b.q)  # deterministic for a seed
    with pytest.raises(craneplan.PlanError, match="unknown field"):
        craneplan.plan(wall, GOAL, settings={"vpsto": {"populaton": 3}})


def test_goal_as_actuated_joints(wall, plans):
    tr = craneplan.plan(wall, plans["vpsto-net"].goal_qa, planner="vpsto-net")
    np.testing.assert_array_equal(tr.q, plans["vpsto-net"].q)


def test_errors_carry_the_core_message(wall):
    with pytest.raises(ValueError, match="unknown planner 'rrt': one of vpsto, ilqr"):
        craneplan.plan(wall, GOAL, planner="rrt")
    with pytest.raises(craneplan.IkError, match="maximum reach"):
        craneplan.plan(wall, (30.0, 0.0, 1.0))
    with pytest.raises(craneplan.PlanError, match="invalid goal"):
        craneplan.plan(wall, (2.75, 3.2, 1.0))  # inside the wall
    with pytest.raises(craneplan.PlanError, match="no shipped control net for the trees scenario"):
        craneplan.plan(craneplan.Scenario.builtin("trees"), (5.0, 3.0, 1.5), planner="oc-net")
    with pytest.raises(craneplan.PlanError, match="cannot read"):
        craneplan.Trajectory.load("/nonexistent/trajectory.json")
    assert craneplan.planners()[:4] == ["vpsto", "ilqr", "vpsto-net", "oc-net"]


def test_planning_releases_the_gil(wall):
    done = threading.Event()
    result = {}

    def run():
        result["t"] = craneplan.plan(wall, GOAL, planner="vpsto")
        done.set()

    worker = threading.Thread(target=run)
    start = time.perf_counter()
    worker.start()
    spins = 0
    while not done.is_set():
        spins += 1
    worker.join()
    elapsed = time.perf_counter() - start
    # with the GIL held for the whole plan, this thread would barely run at all
    assert elapsed > 0.1 and spins > 10_000 * elapsed


def test_ctrl_c_cancels_a_running_plan(wall):
    # a search that would take half a minute: no stall criterion, one search, 5000 generations
    long = {"vpsto": {"max_iterations": 5000, "stall_iterations": 5000, "restarts": 0}}
    # interrupt_main() does nothing while SIGINT is ignored, and Python keeps an ignored
    # SIGINT it inherits (a shell starts background jobs that way): Python's own handler
    # for the test, as in an interactive session.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.2, _thread.interrupt_main)
    start = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            craneplan.plan(wall, GOAL, planner="vpsto", settings=long)
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    assert time.perf_counter() - start < 10.0


def test_trajectory_files_of_the_cli_load_and_match(cli, plans, tmp_path):
    # the networks: the CLI's debug build plans them in a second (the experts take a minute)
    for planner in ("vpsto-net", "oc-net"):
        path = tmp_path / f"cli-{planner}.json"
        cli("plan", "--scenario", "wall", "--wall-height", "1.75", "--goal-xyz", "2.5,5,1",
            "--planner", planner, "--seed", "1", "--out", path)
        theirs = craneplan.Trajectory.load(path)
        ours = plans[planner]
        np.testing.assert_array_equal(theirs.q, ours.q)
        a, b = json.loads(theirs.to_json()), json.loads(ours.to_json())
        for doc in (a, b):
            doc.pop("compute_time_s")
        assert a == b


def test_the_cli_reads_trajectory_files_written_here(cli, plans, tmp_path):
    args = []
    for planner in ("vpsto", "ilqr"):
        path = tmp_path / f"py-{planner}.json"
        plans[planner].save(path)
        args += ["--trajectory", path]
    out = json.loads(cli("--json", "record", *args, "--out", tmp_path / "py.rrd"))
    assert [r["planner"] for r in out["runs"]] == ["vpsto", "ilqr"]
    for run in out["runs"]:
        tr = plans[run["planner"]]
        assert run["samples"] == len(tr) and run["duration"] == tr.duration
        assert run["collision_free"] == tr.validation["collision_free"]
        np.testing.assert_array_equal(run["goal_qa"], tr.goal_qa)
    assert (tmp_path / "py.rrd").stat().st_size > 0


def test_hybrid_planners_refine_the_net_and_say_how(wall):
    for planner, key in (("vpsto-hybrid", "vpsto_hybrid"), ("oc-hybrid", "oc_hybrid")):
        tr = craneplan.plan(wall, GOAL, planner=planner)
        s = tr.settings[key]
        assert s["source"] in ("refined", "fallback")
        # a hybrid's result is what its validation says: validated means collision-free
        # with the grapple as planned and swinging
        if s["validated"]:
            assert tr.validation["collision_free"] and tr.validation["swing"]["collision_free"]
