#!/usr/bin/env bash
# Side-by-side CPU time of the reference VP-STO (Python, numpy + pycma) and ours on the
# reference-mirror problem of issue 3, interleaved in one sitting because this machine's
# speed drifts by up to 2x within minutes. Both single-threaded on CPU 1.
#
#   VPSTO_SRC=<vp-sto checkout> PYTHON=<python with numpy, cma> scripts/mirror-compare.sh [ROUNDS]
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-3}
: "${VPSTO_SRC:?set VPSTO_SRC to a checkout of github.com/JuJankowski/vp-sto}"
py=${PYTHON:-python3}
cargo bench -p craneplan --bench vpsto --no-run 2>/dev/null
bench=$(ls -t "${CARGO_TARGET_DIR:-target}"/release/deps/vpsto-* | grep -v '\.d$' | head -1)
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
for r in $(seq "$rounds"); do
    echo "== round $r: reference"
    VPSTO_SRC=$VPSTO_SRC taskset -c 1 "$py" scripts/mirror-reference.py | grep -E 'seed=|SUMMARY' | sed 's/ (cma[^)]*)//g; s/ stop=None//'
    echo "== round $r: craneplan"
    taskset -c 1 "$bench" full | tail -6
done
