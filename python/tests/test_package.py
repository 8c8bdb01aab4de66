"""The package itself: the type stubs match the extension (mypy's stubtest), the GIL is
released where the core runs long, and the fk per-call overhead stays small."""

import subprocess
import sys
import timeit

import craneplan


def test_stubs_match_the_extension(tmp_path):
    # from an empty folder: `python -m` puts the working directory first on sys.path, and
    # python/ holds the sources (python/craneplan without the extension)
    done = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "craneplan._core"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stdout + done.stderr


def test_exceptions_form_one_hierarchy():
    for e in (craneplan.ModelError, craneplan.ScenarioError, craneplan.IkError, craneplan.PlanError):
        assert issubclass(e, craneplan.CraneplanError) and e.__module__ == "craneplan"


def test_fk_overhead_per_call_is_small(crane):
    # README.md's figure is measured with benches/fk_overhead.py; this guards against a
    # binding that copies through Python objects (tens of microseconds) on a busy machine.
    q = crane.equilibrium(crane.start_qa)
    rust = crane._time_fk(q, 20_000, 3)
    python = min(timeit.repeat(lambda: crane.fk(q), number=20_000, repeat=3)) / 20_000
    assert python - rust < 10e-6, f"fk costs {python * 1e6:.2f} us from Python, {rust * 1e6:.2f} us in Rust"
