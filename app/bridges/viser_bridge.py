#!/usr/bin/env python3
"""Browser viewer for craneplan: subscribes to the zenoh keys `craneplan publish` (or the
workbench) publishes and shows the truck, the obstacles and the animated cranes in viser.

    python app/bridges/viser_bridge.py                      # listen on tcp/127.0.0.1:7447, serve http://127.0.0.1:8080
    craneplan publish --scenario wall --goal-xyz 2.5,5.5,0.8 --planners vpsto-net,ilqr

Keys and payloads (JSON, `format` tagged): docs/ZENOH_FORMAT.md. The session is a zenoh
peer on one loopback endpoint with multicast and gossip scouting off. Requirements:
app/bridges/requirements.txt (pinned).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import sys
import threading
import time

import numpy as np
import viser
import zenoh

SCENE_FORMAT = "craneplan.scene/1"
TRAJECTORY_FORMAT = "craneplan.live-trajectory/1"
STATE_FORMAT = "craneplan.state/1"

SCENE_COLORS = {
    "truck": (150, 40, 30),
    "wall": (120, 118, 110),
    "tree": (70, 45, 20),
    "ground": (90, 100, 70),
}
PLANNER_COLORS = {
    "vpsto": (30, 90, 240),
    "ilqr": (205, 30, 170),
    "vpsto-net": (20, 170, 200),
    "oc-net": (240, 140, 20),
}


def zenoh_config(endpoint: str, listen: bool) -> zenoh.Config:
    doc = {
        "mode": "peer",
        "listen": {"endpoints": [endpoint] if listen else []},
        "connect": {"endpoints": [] if listen else [endpoint]},
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
    }
    return zenoh.Config.from_json5(json.dumps(doc))


class Bridge:
    """Turns craneplan messages into viser scene nodes (names with `/` form the tree)."""

    def __init__(self, server: viser.ViserServer, latency_count: int):
        self.server = server
        self.lock = threading.Lock()
        self.nodes: dict[str, object] = {}
        self.shape_sizes: dict[str, tuple] = {}
        self.counts = {"scene": 0, "trajectory": 0, "state": 0, "rejected": 0}
        self.latencies_ns: list[int] = []
        self.latency_count = latency_count
        self.latency_done = threading.Event()
        self.max_clients = 0
        self.last_error = ""
        # Newest state per planner, drawn by `draw_loop`: the zenoh callback stays short, so
        # a slow browser or a busy machine drops frames instead of queueing them.
        self.latest: dict[str, dict] = {}

    # -- zenoh callback (zenoh's thread) ------------------------------------------------
    def on_sample(self, sample: zenoh.Sample) -> None:
        received_ns = time.time_ns()
        key = str(sample.key_expr)
        try:
            doc = json.loads(sample.payload.to_bytes())
            fmt = doc.get("format")
            with self.lock:
                if key == "craneplan/scene" and fmt == SCENE_FORMAT:
                    self.show_scene(doc)
                    self.counts["scene"] += 1
                elif key.startswith("craneplan/trajectory/") and fmt == TRAJECTORY_FORMAT:
                    self.show_trajectory(doc)
                    self.counts["trajectory"] += 1
                elif key.startswith("craneplan/state/") and fmt == STATE_FORMAT:
                    if len(self.latencies_ns) < self.latency_count:
                        self.latencies_ns.append(received_ns - int(doc["sent_ns"]))
                        if len(self.latencies_ns) == self.latency_count:
                            self.latency_done.set()
                    self.latest[doc["planner"]] = doc
                    self.counts["state"] += 1
                else:
                    self.counts["rejected"] += 1
        except Exception as e:  # a bad message must not stop the bridge
            self.counts["rejected"] += 1
            self.last_error = f"{key}: {e!r}"

    # -- drawing --------------------------------------------------------------------------
    def add_shape(self, name, shape, half, position, wxyz, color):
        half = [float(h) for h in half]
        if shape == "cylinder":
            handle = self.server.scene.add_cylinder(
                name, radius=half[0], height=2.0 * half[2], color=color,
                position=tuple(position), wxyz=tuple(wxyz),
            )
        else:
            handle = self.server.scene.add_box(
                name, color=color, dimensions=tuple(2.0 * h for h in half),
                position=tuple(position), wxyz=tuple(wxyz),
            )
        self.nodes[name] = handle
        self.shape_sizes[name] = tuple(round(h, 3) for h in half)
        return handle

    def show_scene(self, doc):
        for name in [n for n in self.nodes if n.startswith("/scene/")]:
            self.nodes.pop(name).remove()
        for o in doc["obstacles"]:
            color = SCENE_COLORS.get(o["kind"], (128, 128, 128))
            self.add_shape(f"/scene/{o['kind']}/{o['name']}", o["shape"], o["half_extents"],
                           o["position"], o["wxyz"], color)

    def show_trajectory(self, doc):
        planner = doc["planner"]
        color = PLANNER_COLORS.get(planner, (90, 90, 90))
        path = np.asarray(doc["gripper_path"], dtype=np.float32)
        if len(path) >= 2:
            segments = np.stack([path[:-1], path[1:]], axis=1)
            name = f"/paths/{planner}"
            self.nodes[name] = self.server.scene.add_line_segments(name, points=segments, colors=color, thickness=0.04)
        if doc.get("goal") is not None:
            name = f"/goals/{planner}"
            self.nodes[name] = self.server.scene.add_icosphere(
                name, radius=0.15, color=(240, 200, 20), position=tuple(doc["goal"]))

    def show_state(self, doc):
        planner = doc["planner"]
        color = PLANNER_COLORS.get(planner, (90, 90, 90))
        with self.server.atomic():
            for shape_name, s in doc["shapes"].items():
                name = f"/crane/{planner}/{shape_name}"
                size = tuple(round(float(h), 3) for h in s["half_extents"])
                handle = self.nodes.get(name)
                if handle is None or self.shape_sizes.get(name) != size:
                    # New, or the telescope changed length: (re)create the node.
                    self.add_shape(name, s["shape"], s["half_extents"], s["position"], s["wxyz"], color)
                else:
                    handle.position = tuple(s["position"])
                    handle.wxyz = tuple(s["wxyz"])
            chain = np.asarray(doc["chain"], dtype=np.float32)
            name = f"/crane/{planner}/links"
            self.nodes[name] = self.server.scene.add_line_segments(
                name, points=np.stack([chain[:-1], chain[1:]], axis=1), colors=color, thickness=0.06)

    def draw_latest(self) -> None:
        with self.lock:
            pending, self.latest = self.latest, {}
            try:
                for doc in pending.values():
                    self.show_state(doc)
            except Exception as e:
                self.counts["rejected"] += 1
                self.last_error = f"state: {e!r}"

    def draw_loop(self, stop: threading.Event, hz: float) -> None:
        while not stop.wait(1.0 / hz):
            self.draw_latest()

    def status(self) -> dict:
        with self.lock:
            self.max_clients = max(self.max_clients, len(self.server.get_clients()))
            # viser's own scene tree (what it sends to browsers), not our bookkeeping.
            tree = getattr(self.server.scene, "_handle_from_node_name", None)
            return {
                "nodes": sorted(tree if tree is not None else self.nodes),
                "counts": dict(self.counts),
                "max_clients": self.max_clients,
                "last_error": self.last_error,
            }


def latency_report(latencies_ns: list[int]) -> dict:
    ms = sorted(x / 1e6 for x in latencies_ns)
    p99 = ms[min(len(ms) - 1, int(np.ceil(0.99 * len(ms))) - 1)]
    return {
        "messages": len(ms),
        "median_ms": statistics.median(ms),
        "p99_ms": p99,
        "max_ms": ms[-1],
        "min_ms": ms[0],
    }


def write_json(path: str, doc: dict) -> None:
    tmp = f"{path}.part"
    with open(tmp, "w") as f:
        json.dump(doc, f, indent=1)
    os.replace(tmp, path)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--endpoint", default="tcp/127.0.0.1:7447", help="zenoh endpoint, tcp/HOST:PORT")
    ap.add_argument("--connect", action="store_true",
                    help="connect to a peer listening on the endpoint (default: listen on it)")
    ap.add_argument("--host", default="127.0.0.1", help="viser web server host")
    ap.add_argument("--port", type=int, default=8080, help="viser web server port")
    ap.add_argument("--status", help="keep a JSON status file here (scene-tree nodes, message counts)")
    ap.add_argument("--latency-out", help="after --latency-count state messages, write their latency (JSON) here")
    ap.add_argument("--latency-count", type=int, default=1000)
    ap.add_argument("--fps", type=float, default=30.0, help="crane updates per second sent to the browser")
    ap.add_argument("--exit-after", type=float, help="stop after this many seconds")
    args = ap.parse_args(argv)
    if not args.endpoint.startswith("tcp/") or ":" not in args.endpoint[4:]:
        print(f"--endpoint '{args.endpoint}': expected tcp/HOST:PORT", file=sys.stderr)
        return 2

    server = viser.ViserServer(host=args.host, port=args.port)
    server.scene.set_up_direction("+z")
    # Behind and above the crane, looking across the truck into the work area.
    server.initial_camera.position = (-9.0, -8.0, 9.0)
    server.initial_camera.look_at = (3.0, 2.5, 1.0)
    bridge = Bridge(server, args.latency_count if args.latency_out else 0)
    try:
        session = zenoh.open(zenoh_config(args.endpoint, listen=not args.connect))
    except Exception as e:
        print(f"cannot open a zenoh session on {args.endpoint}: {e}", file=sys.stderr)
        return 1
    subscriber = session.declare_subscriber("craneplan/**", bridge.on_sample)
    print(f"viser_bridge: zenoh {args.endpoint}, viewer http://{args.host}:{args.port}", flush=True)

    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    drawer = threading.Thread(target=bridge.draw_loop, args=(stop, args.fps), daemon=True)
    drawer.start()
    started = time.monotonic()
    latency_written = False
    while not stop.is_set():
        stop.wait(0.25)
        if args.status:
            write_json(args.status, bridge.status())
        if args.latency_out and not latency_written and bridge.latency_done.is_set():
            report = latency_report(bridge.latencies_ns)
            write_json(args.latency_out, report)
            print(f"latency over {report['messages']} state messages: median {report['median_ms']:.3f} ms, "
                  f"p99 {report['p99_ms']:.3f} ms", flush=True)
            latency_written = True
        if args.exit_after is not None and time.monotonic() - started > args.exit_after:
            break
    stop.set()
    drawer.join(timeout=2.0)
    bridge.draw_latest()
    if args.status:
        write_json(args.status, bridge.status())
    subscriber.undeclare()
    session.close()
    server.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
