#!/usr/bin/env bash
# Interleaved A/B of reference-mirror bench binaries (copies of
# target/release/deps/vpsto-<hash> built from two versions of the code): ROUNDS rounds, each binary
# once per round (`full`: 1000 generations, seeds 1-5) on CPU 1; prints min and median CPU
# per plan. Min-of-rounds is the figure to compare: this VM's speed drifts by up to 2x.
#
#   scripts/mirror-ab.sh ROUNDS BINARY...
set -euo pipefail
rounds=$1
shift
declare -A res
for _ in $(seq "$rounds"); do
    for b in "$@"; do
        ms=$(taskset -c 1 "$b" full | sed -n 's/.*median CPU per plan (single thread) \([0-9.]*\) ms/\1/p')
        res[$b]="${res[$b]:-} $ms"
    done
done
for b in "$@"; do
    echo "$b ${res[$b]}" | python3 -c "
import sys
f = sys.stdin.read().split()
v = sorted(map(float, f[1:]))
print(f'{f[0]}: min {v[0]:.1f} ms, median {v[len(v) // 2]:.1f} ms per plan (rounds: {\" \".join(f[1:])})')"
done
