#!/usr/bin/env python3
"""The seeds table of `scripts/reproduce.sh --only seeds`: for each chosen cell, the
collision rate of the nets trained with seeds 1-3 and of the shipped net, on the tuning
set and on the test set, each with its Wilson 95 % interval (from the eval report's
summary.json), and mean ± sd over the three seeds.

    scripts/seeds-table.py DIR      # DIR holds TAG-seedN-{tune,test}/ and TAG-shipped-{tune,test}/
"""
import json
import statistics
import sys
from pathlib import Path


def wilson(k: int, n: int, z: float = 1.959963984540054):
    """Wilson score interval (for reports written before summary.json carried it)."""
    if n == 0:
        return [0.0, 1.0]
    p = k / n
    den = 1 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z / den * (p * (1 - p) / n + z * z / (4 * n * n)) ** 0.5
    return [max(0.0, mid - half), min(1.0, mid + half)]


def load(d: Path):
    f = d / "summary.json"
    if not f.is_file():
        return None
    r = json.loads(f.read_text())
    s = r["summary"]
    return {
        "n": s["trajectories"],
        "k": s["collisions"],
        "rate": s["collision_rate"],
        "ci": s.get("collision_rate_wilson95") or wilson(s["collisions"], s["trajectories"]),
        "duration": s.get("median_relative_duration_free"),
        "test": r.get("test"),
        "model": r.get("model"),
    }


def cell(x):
    if x is None:
        return "—"
    lo, hi = x["ci"]
    return f"{100 * x['rate']:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}] ({x['k']}/{x['n']})"


def main() -> int:
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    root = Path(sys.argv[1])
    tags = sorted({p.name.split("-seed")[0] for p in root.glob("*-seed*-t*") if p.is_dir()})
    if not tags:
        print(f"seeds-table.py: no TAG-seedN-tune/test reports in {root}", file=sys.stderr)
        return 1
    names = {"vp": "via-point net", "oc": "control net"}
    print("| net | set | seed 1 | seed 2 | seed 3 | mean ± sd (seeds) | shipped |")
    print("|---|---|---|---|---|---|---|")
    for tag in tags:
        for s in ("tune", "test"):
            runs = [load(root / f"{tag}-seed{k}-{s}") for k in (1, 2, 3)]
            rates = [100 * r["rate"] for r in runs if r is not None]
            spread = (
                f"{statistics.mean(rates):.1f} ± {statistics.stdev(rates):.1f} %" if len(rates) >= 2 else "—"
            )
            shipped = load(root / f"{tag}-shipped-{s}")
            if all(r is None for r in runs + [shipped]):
                continue  # no report of this set (e.g. the tuning set not generated)
            where = next((r["test"] for r in runs + [shipped] if r is not None), "?")
            label = "tuning" if s == "tune" else "test"
            print(
                f"| {names.get(tag, tag)} | {label} (`{where}`) | "
                + " | ".join(cell(r) for r in runs)
                + f" | {spread} | {cell(shipped)} |"
            )
    print()
    print("Collision rate (dense validation, grapple hanging) with its Wilson 95 % interval and")
    print("(collisions / trajectories); mean ± sd over the three training seeds.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
