"""The reference VP-STO (github.com/JuJankowski/vp-sto, not vendored here) on the
reference-mirror problem of issue 3, for a side-by-side CPU-time comparison with
`cargo bench -p craneplan --bench vpsto -- full` (scripts/mirror-compare.sh runs both).

Needs a checkout of vp-sto (VPSTO_SRC, the folder holding its `vpsto/` package) and a
Python with numpy and cma. Run single-threaded:
  OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 taskset -c 1 python scripts/mirror-reference.py
"""
import os
import sys
import time
import warnings

warnings.filterwarnings("ignore", message="Could not import matplotlib")

if not os.environ.get("VPSTO_SRC"):
    sys.exit("set VPSTO_SRC to a checkout of github.com/JuJankowski/vp-sto (the folder holding vpsto/)")
sys.path.insert(0, os.environ["VPSTO_SRC"])

import numpy as np
import cma

import vpsto.vpsto as vpsto_mod
from vpsto.vpsto import VPSTO, VPSTOOptions

NDOF = 5
N_EVAL = 100
POP = 50
N_VIA = 9
VEL_LIM = np.array([1.0, 1.0, 1.0, 0.8, 0.8])
ACC_LIM = np.array([4.0, 4.0, 4.0, 6.0, 6.0])
RTOL = 1e-9

_OrigES = cma.CMAEvolutionStrategy
_state = {"seed": None, "es": None, "last_stop": None, "loss_calls": 0, "loss_evals": 0}


class SeededES(_OrigES):
    """Wrapper adding 'seed' to the options dict and recording stop() results."""

    def __init__(self, x0, sigma0, inopts=None, *args, **kwargs):
        opts = dict(inopts or {})
        opts["seed"] = _state["seed"]
        super().__init__(x0, sigma0, opts, *args, **kwargs)
        _state["es"] = self
        _state["last_stop"] = None

    def stop(self, *args, **kwargs):
        res = super().stop(*args, **kwargs)
        if res:
            _state["last_stop"] = dict(res)
        return res


cma.CMAEvolutionStrategy = SeededES
vpsto_mod.cma.CMAEvolutionStrategy = SeededES  # same module object; explicit


def loss(candidates):
    q = candidates["pos"]     # (pop, N_eval, ndof)
    dq = candidates["vel"]
    ddq = candidates["acc"]
    T = candidates["T"]       # (pop,)
    n_eval = q.shape[1]
    ndof = q.shape[2]
    inside = np.all(np.abs(q - 0.5) < 0.25, axis=2)            # (pop, N_eval)
    n_coll = inside.sum(axis=1)
    viol = (np.abs(dq) > VEL_LIM * (1.0 + RTOL)) | (np.abs(ddq) > ACC_LIM * (1.0 + RTOL))
    n_viol = viol.sum(axis=(1, 2))
    _state["loss_calls"] += 1
    _state["loss_evals"] += len(T)
    return T + 1000.0 * n_coll / n_eval + 1000.0 * n_viol / (ndof * n_eval)


def run_seed(seed):
    opt = VPSTOOptions(ndof=NDOF)
    opt.vel_lim = VEL_LIM
    opt.acc_lim = ACC_LIM
    opt.N_eval = N_EVAL
    opt.N_via = N_VIA
    opt.pop_size = POP
    opt.max_iter = 1000
    opt.sigma_init = 0.5
    opt.verbose = False
    opt.multithreading = False
    planner = VPSTO(opt)

    q0 = np.zeros(NDOF)
    qT = np.ones(NDOF)
    dq0 = np.zeros(NDOF)
    dqT = np.zeros(NDOF)

    np.random.seed(seed)
    _state["seed"] = seed
    _state["loss_calls"] = 0
    _state["loss_evals"] = 0

    c0 = time.process_time()
    w0 = time.perf_counter()
    sol = planner.minimize(loss, q0, dq0=dq0, qT=qT, dqT=dqT, T=None)
    w1 = time.perf_counter()
    c1 = time.process_time()

    es = _state["es"]
    return {
        "seed": seed,
        "dim": len(es.mean),
        "cpu_ms": (c1 - c0) * 1e3,
        "wall_ms": (w1 - w0) * 1e3,
        "iters": _state["loss_calls"],
        "cma_countiter": es.countiter,
        "evals": _state["loss_evals"],
        "cma_countevals": es.countevals,
        "T_best": float(sol.T_best),
        "c_best": float(sol.c_best),
        "stop": _state["last_stop"],
    }


def main():
    print("python", sys.version.split()[0], "numpy", np.__version__, "cma", cma.__version__)
    print("env OMP=%s OPENBLAS=%s MKL=%s affinity=%s" % (
        os.environ.get("OMP_NUM_THREADS"), os.environ.get("OPENBLAS_NUM_THREADS"),
        os.environ.get("MKL_NUM_THREADS"), sorted(os.sched_getaffinity(0))))
    results = []
    for seed in range(1, 6):
        r = run_seed(seed)
        results.append(r)
        print("seed=%d dim=%d cpu_ms=%.1f wall_ms=%.1f iters=%d (cma countiter=%d) evals=%d "
              "(cma countevals=%d) T_best=%.6f c_best=%.6f stop=%s" % (
                  r["seed"], r["dim"], r["cpu_ms"], r["wall_ms"], r["iters"], r["cma_countiter"],
                  r["evals"], r["cma_countevals"], r["T_best"], r["c_best"], r["stop"]))
        sys.stdout.flush()
    cpu = [r["cpu_ms"] for r in results]
    Ts = [r["T_best"] for r in results]
    print("SUMMARY median_cpu_ms_per_plan=%.1f median_wall_ms=%.1f median_T=%.6f T_per_seed=%s" % (
        float(np.median(cpu)), float(np.median([r["wall_ms"] for r in results])),
        float(np.median(Ts)), [round(t, 6) for t in Ts]))


if __name__ == "__main__":
    main()
