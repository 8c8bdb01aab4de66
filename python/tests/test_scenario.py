"""Scenarios and collision queries: shipped files, validation errors, analytic distances,
and agreement with the command-line tool (`craneplan scenario validate`, `craneplan check`)."""

import json

import numpy as np
import pytest
from conftest import ASSETS

import craneplan


def test_builtins_equal_the_shipped_files():
    for name in craneplan.Scenario.builtin_names():
        s = craneplan.Scenario.load(ASSETS / "scenarios" / f"{name}.toml")
        assert s == craneplan.Scenario.builtin(name)
        assert s.kind == name
    assert craneplan.Scenario.wall(1.75).obstacles == {"kind": "wall", "height": 1.75}
    trees = craneplan.Scenario.trees((1.0, 4.0), (4.0, 5.5))
    assert trees.obstacles == {"kind": "trees", "positions": [[1.0, 4.0], [4.0, 5.5]]}
    np.testing.assert_array_equal(trees.parameters, [1.0, 4.0, 4.0, 5.5])
    assert craneplan.Scenario.none().parameters.shape == (0,)


def test_toml_round_trip(tmp_path):
    s = craneplan.Scenario.trees((1.0, 4.0), (4.0, 5.5))
    path = tmp_path / "t.toml"
    s.save(path)
    assert craneplan.Scenario.load(path) == s
    assert craneplan.Scenario.from_toml(s.to_toml()) == s


def test_invalid_fields_raise_scenario_error_naming_the_field(tmp_path):
    with pytest.raises(craneplan.ScenarioError, match=r"obstacles\.height.*\[0\.3, 3\.5\]"):
        craneplan.Scenario.wall(4.0)
    with pytest.raises(craneplan.ScenarioError, match="obstacles.positions"):
        craneplan.Scenario.trees((100.0, 4.0), (4.0, 5.5))
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\ngoal_qa = [0, 9, 0, 0, 0]\n[obstacles]\nkind = "none"\n')
    with pytest.raises(craneplan.ScenarioError, match=r"goal_qa\[1\]"):
        craneplan.Scenario.load(bad)
    with pytest.raises(craneplan.ScenarioError, match="cannot read scenario file"):
        craneplan.Scenario.load(tmp_path / "missing.toml")
    with pytest.raises(craneplan.ScenarioError, match="no built-in scenario"):
        craneplan.Scenario.builtin("forest")


def test_start_is_free_and_witness_points_are_consistent(crane):
    for name in craneplan.Scenario.builtin_names():
        s = craneplan.Scenario.builtin(name)
        r = s.check(crane.start_qa)
        assert r["collision"] is False and r["depth"] == 0.0
        d = np.array([p["distance"] for p in r["pairs"]])
        assert r["min_distance"] == d.min() > 0
        np.testing.assert_array_equal(s.distances(crane.start_qa), d)
        assert s.collision_free(crane.start_qa)
        for p in r["pairs"]:
            gap = p["point_on_body"] - p["point_on_obstacle"]
            assert np.linalg.norm(gap) == pytest.approx(p["distance"], abs=1e-6)
            np.testing.assert_allclose(gap, p["distance"] * p["normal"], atol=1e-6)
    # 21 truck pairs (3 bodies x 7 boxes) plus the scenario's obstacles
    assert len(craneplan.Scenario.none().check(crane.start_qa)["pairs"]) == 21


def test_raising_the_wall_under_the_grapple_shortens_its_distance_by_the_same(crane):
    qa = crane.ik((2.75, 3.2, 4.5))  # above the wall's centre
    d = {}
    for h in (1.0, 1.5):
        pairs = craneplan.Scenario.wall(h).check(qa)["pairs"]
        d[h] = next(p for p in pairs if p["body"] == "grapple" and p["obstacle"] == "wall")
        assert d[h]["normal"][2] > 0.999  # closest to the wall's top face
    assert d[1.0]["distance"] - d[1.5]["distance"] == pytest.approx(0.5, abs=1e-5)


def test_grapple_inside_the_wall_is_a_collision(crane):
    s = craneplan.Scenario.wall(2.0)
    qa = crane.ik((2.75, 3.2, 1.0))
    r = s.check(qa)
    assert r["collision"] is True and r["depth"] > 0.1
    assert r["min_distance"] == pytest.approx(-r["depth"])
    assert not s.collision_free(qa)
    # five actuated values mean: grapple at its hanging equilibrium
    np.testing.assert_array_equal(s.distances(crane.equilibrium(qa)), s.distances(qa))


def test_scenario_file_written_here_is_valid_for_the_cli(cli, tmp_path):
    s = craneplan.Scenario.trees((1.0, 4.0), (4.0, 5.5))
    path = tmp_path / "trees.toml"
    s.save(path)
    out = json.loads(cli("scenario", "validate", path, "--json"))
    assert out["valid"] is True and out["obstacles"] == s.obstacles


def test_check_agrees_with_the_cli(cli, crane, tmp_path):
    s = craneplan.Scenario.wall(2.0)
    path = tmp_path / "wall.toml"
    s.save(path)
    q = crane.equilibrium(crane.ik((2.75, 3.2, 1.0)))
    theirs = json.loads(cli("check", "--scenario", path, "--q", ",".join(repr(float(v)) for v in q), "--json"))
    ours = s.check(q)
    assert ours["collision"] == theirs["collision"]
    assert ours["depth"] == pytest.approx(theirs["depth"], abs=1e-12)
    assert [(p["body"], p["obstacle"]) for p in ours["pairs"]] == [
        (p["body"], p["obstacle"]) for p in theirs["pairs"]
    ]
    for a, b in zip(ours["pairs"], theirs["pairs"]):
        assert a["distance"] == pytest.approx(b["distance"], abs=1e-12)


def test_queries_with_a_crane_loaded_from_its_files(crane):
    loaded = craneplan.Crane(ASSETS / "crane" / "crane.toml")
    s = craneplan.Scenario.wall(2.0)
    q = crane.equilibrium(crane.ik((2.75, 3.2, 1.0)))
    np.testing.assert_array_equal(s.distances(q, crane=loaded), s.distances(q))
    assert s.check(q, crane=loaded)["collision"] is True
