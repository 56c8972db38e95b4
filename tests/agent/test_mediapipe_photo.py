"""MediaPipe Pose run for real, in the agent's own environment, on a real photograph.

The photograph is ultralytics' ``assets/bus.jpg`` (a man standing full length; ``make agent``
installs it, see capture-agent/requirements-photos.txt), cut out and composed into a registered
RGB-D frame 2.5 m from a Kinect v1's colour camera (kinegraph_capture.photo). The landmarks must
lie on him, and the lifted Kinect v1 joints must be a person's: bone lengths of an adult, both
sides alike, his left on his left, head above shoulders above hips above knees above ankles, every
mapped joint confidently tracked, all on his body's depth. Also measured: MediaPipe's time per
frame in video mode (as a take runs it) on this machine's cores, and the tracked rate
``kinegraph-capture bench`` prints beside the depth rate.
"""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest

from agent_env import HERE, agent_py  # noqa: F401  (fixture)
from kinegraph_capture.joints import KINECT_V1_NAMES

J = {n: i for i, n in enumerate(KINECT_V1_NAMES)}


@pytest.fixture(scope="module")
def probe(agent_py):  # noqa: F811
    r = subprocess.run([str(agent_py), str(HERE / "mediapipe_photo_probe.py"), "40"], capture_output=True, text=True,
                       timeout=300, cwd=HERE)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


def _len(j, a, b) -> float:
    return float(np.linalg.norm(j[J[a]] - j[J[b]]))


def test_mediapipe_finds_the_photographed_person(probe):
    lm, vis = np.array(probe["landmarks_px"]), np.array(probe["visibility"])
    assert lm.shape == (33, 2)
    assert (vis >= 0.5).sum() >= 28, vis.round(2).tolist()
    assert sum(probe["on_person"]) >= 31            # the landmarks lie on his silhouette
    # head above hips above ankles in the image (rows grow downwards)
    assert lm[0, 1] < lm[23, 1] < lm[25, 1] < lm[27, 1]


def test_lifted_joints_have_a_persons_proportions(probe):
    j, c = np.array(probe["joints"]), np.array(probe["conf"])
    assert c[J["Spine"]] == 0                        # MediaPipe has no spine landmark
    present = [n for n in KINECT_V1_NAMES if n != "Spine"]
    assert all(c[J[n]] > 0 for n in present), dict(zip(KINECT_V1_NAMES, c.tolist()))
    for n in ("HipCenter", "ShoulderCenter", "Head", "ShoulderLeft", "ShoulderRight", "HipLeft", "HipRight"):
        assert c[J[n]] == 2, n
    assert probe["dropped"] == 0
    z = j[[J[n] for n in present], 2]
    assert np.all((z > 2.3) & (z < 2.6)), z          # on his body, 2.4-2.5 m away, none on the wall (4 m)
    bones = {
        "shoulders": _len(j, "ShoulderLeft", "ShoulderRight"), "hips": _len(j, "HipLeft", "HipRight"),
        "trunk": _len(j, "HipCenter", "ShoulderCenter"), "neck-head": _len(j, "ShoulderCenter", "Head"),
        "upper arm L": _len(j, "ShoulderLeft", "ElbowLeft"), "upper arm R": _len(j, "ShoulderRight", "ElbowRight"),
        "thigh L": _len(j, "HipLeft", "KneeLeft"), "thigh R": _len(j, "HipRight", "KneeRight"),
        "shin L": _len(j, "KneeLeft", "AnkleLeft"), "shin R": _len(j, "KneeRight", "AnkleRight"),
    }
    print({k: round(v, 3) for k, v in bones.items()})
    limits = {"shoulders": (0.22, 0.48), "hips": (0.12, 0.40), "trunk": (0.40, 0.70), "neck-head": (0.10, 0.35),
              "upper arm": (0.18, 0.40), "thigh": (0.28, 0.55), "shin": (0.28, 0.55)}
    for name, length in bones.items():
        lo, hi = limits[name.rsplit(" ", 1)[0] if name[-2:] in (" L", " R") else name]
        assert lo <= length <= hi, (name, length)
    for part in ("upper arm", "thigh", "shin"):      # both sides alike
        a, b = bones[f"{part} L"], bones[f"{part} R"]
        assert abs(a - b) <= 0.25 * (a + b) / 2, (part, a, b)
    # he faces the camera: his left is the camera's +x
    for side in ("Shoulder", "Hip", "Knee", "Ankle"):
        assert j[J[side + "Left"], 0] > j[J[side + "Right"], 0], side
    y = {n: j[J[n], 1] for n in KINECT_V1_NAMES}
    assert y["Head"] > y["ShoulderCenter"] > y["HipCenter"] > (y["KneeLeft"] + y["KneeRight"]) / 2 \
        > (y["AnkleLeft"] + y["AnkleRight"]) / 2
    stature_to_ankles = y["Head"] - (y["AnkleLeft"] + y["AnkleRight"]) / 2
    assert 1.2 <= stature_to_ankles <= 1.7, stature_to_ankles   # the scene makes him 1.75 m tall


def test_mediapipe_time_per_frame_in_video_mode(probe):
    ms = probe["video_ms_median"]
    print(f"MediaPipe Pose (model_complexity=1) on {probe['cpus']} cores: still image {probe['still_ms']} ms; "
          f"video mode median {ms} ms, p90 {probe['video_ms_p90']} ms = {1000 / ms:.1f} fps alone")
    assert probe["video_found"] == probe["video_frames"]   # tracked on every frame of the moving scene
    assert 0 < ms < probe["still_ms"] * 2


def test_bench_prints_the_tracked_skeleton_rate_beside_the_depth_rate(agent_py):  # noqa: F811
    r = subprocess.run([str(agent_py), "-m", "kinegraph_capture.cli", "bench", "--tracking-only", "--seconds", "2"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    line = next(x for x in r.stdout.splitlines() if x.startswith("tracking: "))
    print(line)
    f = dict(kv.split("=", 1) for kv in line[len("tracking: "):].split())
    depth, tracked = float(f["depth_fps"]), float(f["tracked_fps"])
    assert 0 < tracked <= depth <= 31 and int(f["target_fps"]) == 30
    assert int(f["tracked"]) + int(f["interpolated"]) + int(f["without_skeleton"]) == int(f["frames"])
    assert int(f["tracked"]) >= 3 and float(f["mediapipe_ms"]) > 0
