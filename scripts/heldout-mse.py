#!/usr/bin/env python3
"""Loss of a trained MLP on held-out data shards, beside the validation loss it recorded.

`craneplan train --split rows` (the shipped nets' split) holds out 10 % of the *rows*, so a trajectory (and for
trees a layout) can have rows on both sides; this script measures what that hides, by
the same loss (MSE of the standardised targets) on shards the net never saw. It reads the
safetensors files with the standard `safetensors` package and numpy, and re-implements
the forward pass independently (standardise, Linear + ReLU per hidden layer, Linear).

    .venv/bin/python scripts/heldout-mse.py MODEL NAME=GLOB [NAME=GLOB ...]

e.g. `… assets/models/control-none.safetensors "seen=data/none-ilqr-c25/shard-*.safetensors"
"fresh=DIR/shard-00008.safetensors"` (docs/REPRODUCTION.md, "Validation loss and the split").
"""
import glob
import sys

import numpy as np
from safetensors import safe_open
from safetensors.numpy import load_file


def load(path):
    """Tensors and metadata of a safetensors file (the standard reader, tests/requirements.txt)."""
    with safe_open(path, framework="numpy") as f:
        meta = f.metadata() or {}
    return load_file(path), meta


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    net, meta = load(sys.argv[1])
    layers = int(meta["layers"])

    def predict(x):
        h = (x - net["norm.input_mean"]) / net["norm.input_std"]
        for i in range(layers + 1):
            h = h @ net[f"layers.{i}.weight"].T + net[f"layers.{i}.bias"]
            if i < layers:
                h = np.maximum(h, 0.0)
        return h

    print(f"{sys.argv[1]}: recorded train loss {float(meta['train_loss']):.5f}, validation loss {float(meta['val_loss']):.5f}")
    for spec in sys.argv[2:]:
        name, pattern = spec.split("=", 1)
        files = sorted(glob.glob(pattern))
        if not files:
            sys.exit(f"{name}: no files match {pattern}")
        se, count, rows = 0.0, 0, 0
        for path in files:
            t, _ = load(path)
            y = (t["targets"] - net["norm.output_mean"]) / net["norm.output_std"]
            se += float(((predict(t["inputs"]) - y) ** 2).sum())
            count += y.size
            rows += y.shape[0]
        print(f"{name}: MSE {se / count:.5f} over {rows} rows in {len(files)} shard(s)")


if __name__ == "__main__":
    main()
