#!/usr/bin/env python3
"""Independent reference dynamics for craneplan's cross-check test (core/tests/pinocchio.rs).

Usage: crosscheck.py INPUT.json OUTPUT.json

INPUT holds the paths of the crane URDF and crane.toml and a list of samples
{"q", "qd", "qdd"} in craneplan's natural coordinates q1..q7 (rad, m for q4). The script
loads the URDF with Pinocchio, evaluates the mass matrix, gravity, bias and inverse
dynamics and writes them, in natural coordinates, to OUTPUT:

  {"pinocchio_version", "numpy_version", "tree_joints": [...], "G": [[...]],
   "samples": [{"D": 7x7, "g": 7, "bias": 7, "tau": 7,
                "mimic_model": {"D", "g", "tau"} or absent}]}

Nothing is taken from craneplan's own model code: the map from natural coordinates to
Pinocchio's joints is rebuilt here from crane.toml's `joints` list (which URDF joint
drives each coordinate) and the URDF's <mimic> tags, and Pinocchio's joint order is
matched by joint name. The URDF is loaded with mimic=False, so Pinocchio sees the second
telescope stage as an independent joint (8 DoF); with G the 8x7 map q_tree = G q:

  D7 = G^T D8 G,   g7 = G^T g8,   tau7 = G^T tau8(Gq, Gqd, Gqdd).

If this Pinocchio also supports mimic joints natively (mimic=True), those values are
returned too, as a second, differently computed reference.
"""

import json
import sys
import tomllib
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin


def mimic_table(urdf_path):
    """URDF joint name -> (driving joint name, multiplier, offset) for every <mimic>."""
    table = {}
    for joint in ET.parse(urdf_path).getroot().iter("joint"):
        mimic = joint.find("mimic")
        if mimic is not None:
            table[joint.get("name")] = (
                mimic.get("joint"),
                float(mimic.get("multiplier", "1.0")),
                float(mimic.get("offset", "0.0")),
            )
    return table


def coordinate_map(model, coord_names, mimics):
    """G (nv x 7) with q_tree = G q, matched by Pinocchio joint names."""
    if model.nq != model.nv:
        raise SystemExit(f"expected only 1-DoF joints, got nq={model.nq} nv={model.nv}")
    G = np.zeros((model.nv, len(coord_names)))
    for jid in range(1, model.njoints):
        name = model.names[jid]
        if model.joints[jid].nv != 1:
            raise SystemExit(f"joint {name} has {model.joints[jid].nv} DoF, expected 1")
        if name in coord_names:
            driver, mult, offset = name, 1.0, 0.0
        elif name in mimics:
            driver, mult, offset = mimics[name]
        else:
            raise SystemExit(f"Pinocchio joint {name} is neither in crane.toml nor a mimic joint")
        if offset != 0.0:
            raise SystemExit(f"mimic offset of {name} is not supported by this check")
        G[model.joints[jid].idx_v, coord_names.index(driver)] = mult
    return G


def full_mass_matrix(model, data, q):
    # Pinocchio's crba fills the upper triangle only: symmetrise explicitly.
    M = pin.crba(model, data, q).copy()
    return np.triu(M) + np.triu(M, 1).T


def main():
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    with open(sys.argv[1]) as f:
        job = json.load(f)
    with open(job["params"], "rb") as f:
        coord_names = list(tomllib.load(f)["joints"])
    urdf = job["urdf"]

    tree = pin.buildModelFromUrdf(urdf, mimic=False)
    if not np.allclose(tree.gravity.linear, [0.0, 0.0, -9.81]):
        raise SystemExit(f"unexpected Pinocchio gravity {tree.gravity.linear}")
    G = coordinate_map(tree, coord_names, mimic_table(urdf))

    # Native mimic support (Pinocchio >= 3.4); optional second reference.
    try:
        native = pin.buildModelFromUrdf(urdf, mimic=True)
        if native.nv != len(coord_names):
            native = None
        else:
            # Natural coordinate k -> native velocity index, by the driving joint's name.
            native_idx = [native.joints[native.getJointId(n)].idx_v for n in coord_names]
    except Exception:  # noqa: BLE001 - any failure just means: no native mimic check
        native = None

    out = []
    for s in job["samples"]:
        q, qd, qdd = (np.array(s[k], dtype=float) for k in ("q", "qd", "qdd"))
        q8, qd8, qdd8 = G @ q, G @ qd, G @ qdd
        # Fresh Data for every sample: with pin 4.1.0, crba on the native mimic model
        # leaves stale entries in data.M from the previous call (seen here: 8 % errors on
        # the second sample), so no state is carried between samples at all.
        tree_data = tree.createData()
        D8 = full_mass_matrix(tree, tree_data, q8)
        g8 = pin.computeGeneralizedGravity(tree, tree_data, q8).copy()
        h8 = pin.nonLinearEffects(tree, tree_data, q8, qd8).copy()
        tau8 = pin.rnea(tree, tree_data, q8, qd8, qdd8).copy()
        row = {
            "D": (G.T @ D8 @ G).tolist(),
            "g": (G.T @ g8).tolist(),
            "bias": (G.T @ h8).tolist(),
            "tau": (G.T @ tau8).tolist(),
        }
        if native is not None:
            P = np.zeros((native.nv, len(coord_names)))
            for k, i in enumerate(native_idx):
                P[i, k] = 1.0
            qn, qdn, qddn = P @ q, P @ qd, P @ qdd
            native_data = native.createData()
            Dn = full_mass_matrix(native, native_data, qn)
            row["mimic_model"] = {
                "D": (P.T @ Dn @ P).tolist(),
                "g": (P.T @ pin.computeGeneralizedGravity(native, native_data, qn)).tolist(),
                "tau": (P.T @ pin.rnea(native, native_data, qn, qdn, qddn)).tolist(),
            }
        out.append(row)

    result = {
        "pinocchio_version": pin.__version__,
        "numpy_version": np.__version__,
        "tree_joints": [tree.names[j] for j in range(1, tree.njoints)],
        "G": G.tolist(),
        "native_mimic": native is not None,
        "samples": out,
    }
    with open(sys.argv[2], "w") as f:
        json.dump(result, f)


if __name__ == "__main__":
    main()
