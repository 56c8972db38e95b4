"""Write a viewer package made by the Python encoder, for the Node and browser tests.

Usage: python make_fixture.py OUT_DIR [--points N] [--pipeline]

With ``--pipeline`` the package is ``encode_package`` of a real ``build_graph`` of the
synthetic demo skeletons (no clouds), for checking the player against the core's figures.

Three synthetic motions (a figure swinging its arms; a cloud of N points per frame around the
joints, coloured in m1 and m3, uncoloured in m2), several transitions per pair, a pair without a
direct transition (m1 -> m3 goes through m2), transition splices with and without deformed
clouds, loop splices in m1 and m3 (none in m2). Besides the package it writes ``truth.json``: a few points decoded
by the Python decoder, to check the JavaScript decoder against.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from kinegraph.motion import Motion
from kinegraph.motion.io.viewer_package import MANIFEST, SpliceFrames, decode_package, encode_graph

FPS = 30.0


def actor(F: int, points: int, phase: float, seed: int, colors: bool) -> Motion:
    rng = np.random.default_rng(seed)
    t = np.arange(F) / FPS
    # a standing figure about 1.8 m tall, 2.5 m from the sensor
    base = np.array(
        [[0, 1.0, 2.5], [0, 1.25, 2.5], [0, 1.5, 2.5], [0, 1.7, 2.5], [-0.2, 1.45, 2.5], [-0.45, 1.45, 2.5], [-0.65, 1.45, 2.5], [-0.72, 1.45, 2.5],
         [0.2, 1.45, 2.5], [0.45, 1.45, 2.5], [0.65, 1.45, 2.5], [0.72, 1.45, 2.5], [-0.1, 0.95, 2.5], [-0.12, 0.5, 2.5], [-0.12, 0.1, 2.5], [-0.12, 0.02, 2.4],
         [0.1, 0.95, 2.5], [0.12, 0.5, 2.5], [0.12, 0.1, 2.5], [0.12, 0.02, 2.4]], np.float32)
    joints = np.repeat(base[None], F, axis=0).copy()
    swing = np.sin(2 * np.pi * t / 2.0 + phase)[:, None]
    for k, r in ((5, 0.25), (6, 0.45), (7, 0.52)):
        joints[:, k, 1] += r * swing[:, 0]
    for k, r in ((9, 0.25), (10, 0.45), (11, 0.52)):
        joints[:, k, 1] -= r * swing[:, 0] * 0.5
    offsets = np.arange(F + 1, dtype=np.int64) * points
    owner = np.repeat(np.arange(F), points)
    bones = np.array([(0, 1), (1, 2), (2, 3), (2, 4), (4, 5), (5, 6), (6, 7), (2, 8), (8, 9), (9, 10), (10, 11), (0, 12), (12, 13), (13, 14), (0, 16), (16, 17), (17, 18)])
    b = bones[rng.integers(0, len(bones), F * points)]
    u = rng.random(F * points)[:, None].astype(np.float32)
    pts = joints[owner, b[:, 0]] * (1 - u) + joints[owner, b[:, 1]] * u + rng.normal(0, 0.04, (F * points, 3)).astype(np.float32)
    cols = None
    if colors:
        cols = np.clip(np.array([200, 120, 80]) + rng.normal(0, 25, (F * points, 3)), 0, 255).astype(np.uint8)
    return Motion.from_joints(joints, FPS, name=f"take{seed}", points=pts.astype(np.float32), point_offsets=offsets, colors=cols)


GRAPH = {
    "format": "kinegraph.graph/1",
    "fps": FPS,
    "motions": [
        {"id": "m1", "name": "arm raise", "frames": 120, "loop": {"start": 20, "end": 109, "cost": 0.1}},
        {"id": "m2", "name": "twist", "frames": 100, "loop": {"start": 30, "end": 89, "cost": 0.2}},
        {"id": "m3", "name": "jump", "frames": 90, "loop": {"start": 10, "end": 79, "cost": 0.2}},
    ],
    "transitions": [
        {"from": "m1", "to": "m2", "from_frame": 50, "to_frame": 10, "cost": 0.3},
        {"from": "m1", "to": "m2", "from_frame": 95, "to_frame": 60, "cost": 0.3},
        {"from": "m2", "to": "m1", "from_frame": 70, "to_frame": 40, "cost": 0.3},
        {"from": "m2", "to": "m3", "from_frame": 40, "to_frame": 20, "cost": 0.3},
        {"from": "m3", "to": "m2", "from_frame": 60, "to_frame": 50, "cost": 0.3},
    ],
    "params": {},
}
N = 2
#: splices: (edge, index, carries deformed clouds)
SPLICES = [("transition", 0, True), ("transition", 1, False), ("transition", 2, True), ("transition", 3, False),
           ("transition", 4, True), ("loop", 0, False), ("loop", 2, True)]


def make_splices(motions: list[Motion]) -> list[SpliceFrames]:
    ids = [m["id"] for m in GRAPH["motions"]]
    out = []
    for edge, index, with_cloud in SPLICES:
        if edge == "transition":
            t = GRAPH["transitions"][index]
            a, p, b, q1 = ids.index(t["from"]), t["from_frame"], ids.index(t["to"]), t["to_frame"]
        else:
            lp = GRAPH["motions"][index]["loop"]
            a, p, b, q1 = index, lp["end"], index, lp["start"]
        replaced = np.array([[a, f] for f in range(p - N + 1, p + 1)] + [[b, f] for f in range(q1, q1 + N)], np.int64)
        # a linear blend from A's last replaced pose to B's first, enough to tell splices apart
        w = np.linspace(0, 1, 2 * N)[:, None, None].astype(np.float32)
        ja, jb = motions[a].joints[replaced[N - 1, 1]], motions[b].joints[replaced[N, 1]]
        joints = (ja[None] * (1 - w) + jb[None] * w).astype(np.float32)
        if not with_cloud:
            out.append(SpliceFrames(edge, index, replaced, joints))
            continue
        clouds = [motions[m].cloud(f) for m, f in replaced]
        off = np.concatenate([[0], np.cumsum([len(c) for c in clouds])]).astype(np.int64)
        cols = np.concatenate([motions[m].cloud_colors(f) for m, f in replaced]) if all(motions[m].colors is not None for m, _ in replaced) else None
        out.append(SpliceFrames(edge, index, replaced, joints, np.concatenate(clouds), off, cols))
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--points", type=int, default=2000)
    ap.add_argument("--pipeline", action="store_true")
    args = ap.parse_args()
    if args.pipeline:
        from kinegraph.motion.params import preset
        from kinegraph.motion.pipeline import build_graph
        from kinegraph.motion.synth.synthetic import demo_motions
        from kinegraph.motion.io.viewer_package import encode_package

        files = encode_package(build_graph(demo_motions(), preset("default")))
    else:
        motions = [actor(120, args.points, 0.0, 1, True), actor(100, args.points, 1.0, 2, False), actor(90, args.points, 2.0, 3, True)]
        files = encode_graph(motions, GRAPH, make_splices(motions))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name, data in files.items():
        (out / name).write_bytes(data)
    dec = decode_package(files)
    samples = []
    for bi, blk in enumerate(dec["blocks"]):
        for local in (0, blk["boxes"].shape[0] - 1):
            a, z = int(blk["offsets"][local]), int(blk["offsets"][local + 1])
            for i in (0, (z - a) // 2, z - a - 1) if z > a else ():
                samples.append({"block": bi, "local": local, "i": i, "xyz": blk["positions"][a + i].tolist(),
                                "joint0": blk["joints"][local, 0].tolist()})
    (out / "truth.json").write_text(json.dumps({"samples": samples, "manifest": MANIFEST}))


if __name__ == "__main__":
    main()
