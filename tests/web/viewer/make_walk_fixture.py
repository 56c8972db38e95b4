"""Write a viewer package whose figure wanders over the floor, for the camera-follow tests.

Usage: python make_walk_fixture.py OUT_DIR [--points N]

Three motions of a figure stepping from side to side (its whole body sways 0.5 m either way along
x, period 2 s) while swinging its arms. Each motion's loop is one sway. Transitions go round
m1 -> m2 -> m3 -> m1 (and back): each leaves where the figure is furthest to one side
(x = +0.5 m, frame 75) and lands where the target is furthest to the other (x = -0.5 m before
frame 46), with the floor alignment (a turn about the vertical plus a floor translation, the
graph.json convention, docs/graph-json.md "Floor alignment") that joins the two hips. So the
figure never jumps, and every transition carries it about a metre further over the floor, as a
walk would. Prints one JSON line: the transitions' alignments and the hip path the player's
world matrix should follow for the cycle m1 -> m2 -> m3 -> m1.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from kinegraph.motion import Motion
from kinegraph.motion.io.viewer_package import SpliceFrames, encode_graph

FPS = 30.0
F = 100
PERIOD = 60  # frames of one sway
LOOP = {"start": 20, "end": 79, "cost": 0.05}  # (start - 1, end) are one period apart
FROM_FRAME = 75  # x = +0.5 m (sin peak)
TO_FRAME = 46  # frame 45 (x = -0.5 m) matches the source's from_frame
N = 2
ORDER = ["m1", "m2", "m3"]
#: (from, to, turn about the vertical in radians)
EDGES = [("m1", "m2", 0.25), ("m2", "m3", -0.2), ("m3", "m1", -0.05), ("m2", "m1", 0.1), ("m3", "m2", -0.1), ("m1", "m3", 0.0)]

BASE = np.array(
    [[0, 1.0, 2.5], [0, 1.25, 2.5], [0, 1.5, 2.5], [0, 1.7, 2.5], [-0.2, 1.45, 2.5], [-0.45, 1.45, 2.5], [-0.65, 1.45, 2.5], [-0.72, 1.45, 2.5],
     [0.2, 1.45, 2.5], [0.45, 1.45, 2.5], [0.65, 1.45, 2.5], [0.72, 1.45, 2.5], [-0.1, 0.95, 2.5], [-0.12, 0.5, 2.5], [-0.12, 0.1, 2.5], [-0.12, 0.02, 2.4],
     [0.1, 0.95, 2.5], [0.12, 0.5, 2.5], [0.12, 0.1, 2.5], [0.12, 0.02, 2.4]], np.float32)
BONES = np.array([(0, 1), (1, 2), (2, 3), (2, 4), (4, 5), (5, 6), (6, 7), (2, 8), (8, 9), (9, 10), (10, 11), (0, 12), (12, 13), (13, 14), (0, 16), (16, 17), (17, 18)])


def sway(f: np.ndarray | int) -> np.ndarray:
    return 0.5 * np.sin(2 * np.pi * np.asarray(f, dtype=np.float64) / PERIOD)


def walker(points: int, arms: float, seed: int) -> Motion:
    rng = np.random.default_rng(seed)
    f = np.arange(F)
    joints = np.repeat(BASE[None], F, axis=0).copy()
    joints[:, :, 0] += sway(f)[:, None].astype(np.float32)
    swing = np.sin(2 * np.pi * f / PERIOD * 2)
    for k, r in ((5, 0.25), (6, 0.45), (7, 0.52), (9, 0.25), (10, 0.45), (11, 0.52)):
        joints[:, k, 1] += arms * r * swing
    owner = np.repeat(f, points)
    b = BONES[rng.integers(0, len(BONES), F * points)]
    u = rng.random(F * points)[:, None].astype(np.float32)
    pts = joints[owner, b[:, 0]] * (1 - u) + joints[owner, b[:, 1]] * u + rng.normal(0, 0.03, (F * points, 3)).astype(np.float32)
    return Motion.from_joints(joints, FPS, name=f"walk{seed}", points=pts.astype(np.float32),
                              point_offsets=np.arange(F + 1, dtype=np.int64) * points)


def alignment(angle: float, source_hip: np.ndarray, target_hip: np.ndarray) -> dict:
    """graph.json alignment x_source = R_y(angle) x_target + t that puts target_hip on source_hip."""
    c, s = math.cos(angle), math.sin(angle)
    # right-handed about y: (z, x) plane, x' = c x + s z, z' = -s x + c z
    r = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    t = np.asarray(source_hip, np.float64) - r @ np.asarray(target_hip, np.float64)
    t[1] = 0.0
    m = np.eye(4)
    m[:3, :3] = r
    m[:3, 3] = t
    return {"angle": angle, "translation": [float(v) for v in t], "up_axis": 1, "matrix": m.tolist()}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--points", type=int, default=400)
    args = ap.parse_args()
    motions = [walker(args.points, arms, seed) for seed, arms in enumerate((1.0, 0.6, 0.3), start=1)]
    transitions = []
    for a, b, angle in EDGES:
        ma, mb = motions[ORDER.index(a)], motions[ORDER.index(b)]
        al = alignment(angle, ma.joints[FROM_FRAME, 0], mb.joints[TO_FRAME - 1, 0])
        transitions.append({"from": a, "to": b, "from_frame": FROM_FRAME, "to_frame": TO_FRAME, "cost": 0.05, "alignment": al})
    graph = {
        "format": "kinegraph.graph/1", "fps": FPS,
        "motions": [{"id": i, "name": f"walk {i}", "frames": F, "loop": dict(LOOP)} for i in ORDER],
        "transitions": transitions, "params": {"align": {"enabled": True}},
    }
    # transition splices: each replaced frame's own skeleton (the motions join without a jump)
    splices = []
    for k, t in enumerate(transitions):
        a, b = ORDER.index(t["from"]), ORDER.index(t["to"])
        replaced = np.array([[a, f] for f in range(FROM_FRAME - N + 1, FROM_FRAME + 1)] + [[b, f] for f in range(TO_FRAME, TO_FRAME + N)], np.int64)
        joints = np.stack([motions[m].joints[f] for m, f in replaced]).astype(np.float32)
        splices.append(SpliceFrames("transition", k, replaced, joints))
    # no switch-latency figures: the viewer does not show them, and this fixture tests the camera
    files = encode_graph(motions, graph, splices, latency=[])
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name, data in files.items():
        (out / name).write_bytes(data)
    # the hip in world coordinates at each arrival going round m1 -> m2 -> m3 -> m1 -> ...
    world = np.eye(4)
    path = []
    cycle = [transitions[0], transitions[1], transitions[2]]
    for t in cycle * 3:
        world = world @ np.array(t["alignment"]["matrix"])
        hip = motions[ORDER.index(t["to"])].joints[TO_FRAME + N, 0]
        path.append([round(float(v), 3) for v in (world @ np.append(hip, 1.0))[:3]])
    print(json.dumps({"motions": ORDER, "transitions": [{"from": t["from"], "to": t["to"], "alignment": t["alignment"]} for t in transitions], "arrival_hips": path}))


if __name__ == "__main__":
    main()
