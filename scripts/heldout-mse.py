#!/usr/bin/env python3
"""Loss of a trained MLP on held-out data shards, beside the validation loss it recorded.

`craneplan train` holds out 10 % of the *rows* for validation, so a trajectory (and for
trees a layout) can have rows on both sides; this script measures what that hides, by
the same loss (MSE of the standardised targets) on shards the net never saw. It reads the
safetensors files directly (numpy only; an independent re-implementation of the forward
pass: standardise, Linear + ReLU per hidden layer, Linear).

    python3 scripts/heldout-mse.py MODEL NAME=GLOB [NAME=GLOB ...]

e.g. `… assets/models/control-none.safetensors "seen=data/none-ilqr-c25/shard-*.safetensors"
"fresh=DIR/shard-00008.safetensors"` (docs/REPRODUCTION.md, "The validation split").
"""
import glob
import json
import struct
import sys

import numpy as np


def load(path):
    """Tensors and metadata of a safetensors file."""
    with open(path, "rb") as f:
        b = f.read()
    n = struct.unpack("<Q", b[:8])[0]
    header = json.loads(b[8 : 8 + n])
    base = 8 + n
    tensors = {}
    for name, v in header.items():
        if name == "__metadata__":
            continue
        dtype = {"F32": np.float32, "F64": np.float64, "I64": np.int64}[v["dtype"]]
        start, end = v["data_offsets"]
        tensors[name] = np.frombuffer(b[base + start : base + end], dtype=dtype).reshape(v["shape"])
    return tensors, header.get("__metadata__", {})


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
