"""Publish an animation on a running kinegraph server through its REST API, for the browser tests.

Usage: python make_share.py BASE_URL ADMIN_TOKEN [--points N]

Uploads the synthetic demo skeletons (``synthetic.demo_motions``) as native npz files, each frame
given a cloud of N points sampled around its bones (coloured in the first two motions), creates an
animation, builds it, publishes it, and publishes and revokes a second link. Prints one JSON line:
``{"token", "revoked_token", "animation_id", "motions": [{"id", "name"}], "build_s"}``.
"""

from __future__ import annotations

import argparse
import io
import json
import sys
import time

import httpx
import numpy as np

from kinegraph.motion.io.npz import save_npz
from kinegraph.motion.joints import KINECT_V1_BONES
from kinegraph.motion.synth.synthetic import demo_motions

NAMES = ["腕上げ arm raise", "squat", "wave", "march"]


def with_cloud(m, points: int, seed: int, colored: bool):
    rng = np.random.default_rng(seed)
    F = m.n_frames
    bones = np.array(KINECT_V1_BONES)
    b = bones[rng.integers(0, len(bones), F * points)]
    u = rng.random(F * points)[:, None].astype(np.float32)
    owner = np.repeat(np.arange(F), points)
    j = m.joints
    pts = j[owner, b[:, 0]] * (1 - u) + j[owner, b[:, 1]] * u + rng.normal(0, 0.035, (F * points, 3)).astype(np.float32)
    keep = np.repeat(m.valid, points)  # frames without a skeleton get no cloud here
    counts = np.where(m.valid, points, 0)
    cols = None
    if colored:
        part = np.array([(0, 200, 120), (220, 140, 60), (80, 140, 230)], np.uint8)
        cols = part[b[:, 1] % 3][keep]
    return m.replace(points=pts[keep].astype(np.float32), point_offsets=np.concatenate([[0], np.cumsum(counts)]).astype(np.int64), colors=cols)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("base")
    ap.add_argument("token")
    ap.add_argument("--points", type=int, default=1500)
    args = ap.parse_args()
    h = {"Authorization": f"Bearer {args.token}"}
    with httpx.Client(base_url=args.base + "/api/v1", headers=h, timeout=120) as c:
        ids = []
        for k, m in enumerate(demo_motions()):
            buf = io.BytesIO()
            save_npz(with_cloud(m, args.points, k, k < 2), buf)
            r = c.post("/motions", files={"file": (f"take{k}.npz", buf.getvalue(), "application/octet-stream")}, params={"name": NAMES[k]})
            r.raise_for_status()
            ids.append(r.json()[0]["id"])
        anim = c.post("/animations", json={"name": "Exercise corner", "motion_ids": ids, "preset": "default"})
        anim.raise_for_status()
        aid = anim.json()["id"]
        t0 = time.perf_counter()
        job = c.post(f"/animations/{aid}/build")
        job.raise_for_status()
        jid = job.json()["id"]
        while True:
            j = c.get(f"/jobs/{jid}").json()
            if j["status"] in ("succeeded", "failed", "cancelled"):
                break
            time.sleep(0.3)
        if j["status"] != "succeeded":
            sys.exit(f"build {j['status']}: {j.get('error')}")
        build_s = time.perf_counter() - t0
        share = c.post("/shares", json={"animation_id": aid})
        share.raise_for_status()
        gone = c.post("/shares", json={"animation_id": aid})
        gone.raise_for_status()
        c.delete(f"/shares/{gone.json()['id']}").raise_for_status()
        pub = httpx.get(f"{args.base}/api/v1/public/{share.json()['token']}").json()
        print(json.dumps({"token": share.json()["token"], "revoked_token": gone.json()["token"], "animation_id": aid,
                          "motions": pub["motions"], "build_s": round(build_s, 2)}))


if __name__ == "__main__":
    main()
