"""Shared fixtures: the shipped crane, the repository's files, the CLI binary."""

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import craneplan

REPO = Path(__file__).resolve().parents[2]
ASSETS = REPO / "assets"


@pytest.fixture(scope="session")
def crane():
    return craneplan.Crane()


@pytest.fixture()
def rng():
    return np.random.default_rng(2024)


def random_q(rng, crane, n):
    """n configurations inside the position limits, q5 anywhere in (-pi, pi)."""
    lim = crane.limits
    q = rng.uniform(lim["position_lower"], lim["position_upper"], size=(n, 7))
    q[:, 4] = rng.uniform(-np.pi, np.pi, size=n)
    return q


def cli_binary():
    """The `craneplan` binary: $CRANEPLAN_BIN, else one built in the workspace's target/."""
    env = os.environ.get("CRANEPLAN_BIN")
    if env:
        return Path(env)
    for profile in ("release", "debug"):
        p = REPO / "target" / profile / "craneplan"
        if p.is_file():
            return p
    found = shutil.which("craneplan")
    return Path(found) if found else None


@pytest.fixture(scope="session")
def cli():
    """Run the CLI with arguments; skips when no binary is built (set CRANEPLAN_BIN)."""
    binary = cli_binary()
    if binary is None:
        why = "no craneplan binary: build it (cargo build) or set CRANEPLAN_BIN"
        if os.environ.get("CRANEPLAN_REQUIRE_CLI"):
            pytest.fail(why)
        pytest.skip(why)

    def run(*args):
        done = subprocess.run([str(binary), *map(str, args)], capture_output=True, text=True)
        if done.returncode != 0:
            raise AssertionError(f"craneplan {' '.join(map(str, args))} failed:\n{done.stderr}")
        return done.stdout

    return run
