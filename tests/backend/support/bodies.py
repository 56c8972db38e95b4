"""The synthetic body of the cloud tests: a Kinect v1 skeleton with straight legs and both arms
lifted, and point clouds sampled on capsules around its bones (import as ``from bodies import ...``).

One builder for the tests of fitting, deformation and cloud metrics (and the export tests' clouds);
it replaces the three hand-written skeletons and the capsule sampler those tests had. The library's
synthetic people (``kinegraph.motion.synth``: ``synthetic_motion``'s exercising skeletons, the
actor's ray-cast capsule and ellipsoid body, seen from one side only) are for the tests of those
modules and of the pipeline; the cloud tests need a cloud on every side of every bone and a pose
set by one angle, their thresholds were measured on these.

Two builds (proportions) are kept as parameters because tests depend on them:

* ``ADULT``: the body of the deformation and cloud-metric tests (shoulder centre 0.40 m above the
  hip centre, arms of 0.49 m);
* ``CHILD``: the body of the fitting tests, drawn larger (arms of 0.61 m) and shrunk by
  ``scale=0.8`` (a child).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinegraph.motion.joints import KINECT_V1_BONES
from kinegraph.motion.types import Motion

#: Bones (parent, child) of the Kinect v1 skeleton, (19, 2).
BONES = np.asarray(KINECT_V1_BONES)
#: Capsule radius (m) per bone of ``BONES``: spine, neck and head, arms, legs.
RADII = np.array([0.09, 0.08, 0.07, 0.05, 0.04, 0.03, 0.02, 0.05, 0.04, 0.03, 0.02,
                  0.06, 0.05, 0.04, 0.03, 0.06, 0.05, 0.04, 0.03])


@dataclass(frozen=True)
class Build:
    """Proportions in metres, relative to the hip centre (x to the right, y up, z away from the sensor)."""

    spine: float  # height of Spine
    shoulder_centre: float  # height of ShoulderCenter
    head: float  # height of Head
    shoulder: tuple[float, float]  # (sideways, height) of each shoulder
    upper_arm: float
    forearm: float
    hand: float
    hip: tuple[float, float]  # (sideways, height) of each hip joint
    knee: float  # height
    ankle: float  # height
    foot: tuple[float, float]  # (height, depth) of each foot


ADULT = Build(spine=0.2, shoulder_centre=0.4, head=0.56, shoulder=(0.15, 0.38), upper_arm=0.23, forearm=0.2, hand=0.06,
              hip=(0.08, -0.04), knee=-0.38, ankle=-0.7, foot=(-0.74, -0.08))
CHILD = Build(spine=0.25, shoulder_centre=0.5, head=0.7, shoulder=(0.18, 0.48), upper_arm=0.28, forearm=0.25, hand=0.08,
              hip=(0.1, -0.05), knee=-0.48, ankle=-0.88, foot=(-0.92, -0.1))


def arms_skeleton(arm: float, elbow: float = 0.0, *, build: Build = ADULT, root=(0.0, 0.9, 2.5),
                  scale: float = 1.0) -> np.ndarray:
    """(20, 3) float64 Kinect v1 skeleton standing with both arms lifted ``arm`` radians from hanging
    (pi/2: horizontal) in the frontal plane, the right forearm bent ``elbow`` radians further up;
    ``scale`` shrinks the body about its hip centre, which stands at ``root``."""
    j = np.zeros((20, 3))
    j[0], j[1], j[2], j[3] = (0, 0, 0), (0, build.spine, 0), (0, build.shoulder_centre, 0), (0, build.head, 0)
    for side, (s, e, w, h) in ((-1, (4, 5, 6, 7)), (1, (8, 9, 10, 11))):
        j[s] = (side * build.shoulder[0], build.shoulder[1], 0)
        d = np.array([side * np.sin(arm), -np.cos(arm), 0.0])
        j[e] = j[s] + build.upper_arm * d
        if side == 1 and elbow:
            c, s_ = np.cos(elbow), np.sin(elbow)
            d = np.array([d[0] * c - d[1] * s_, d[0] * s_ + d[1] * c, 0.0])
        j[w] = j[e] + build.forearm * d
        j[h] = j[w] + build.hand * d
    x, y = build.hip
    for side, (hp, k, an, f) in ((-1, (12, 13, 14, 15)), (1, (16, 17, 18, 19))):
        j[hp], j[k], j[an] = (side * x, y, 0), (side * x, build.knee, 0), (side * x, build.ankle, 0)
        j[f] = (side * x, build.foot[0], build.foot[1])
    return scale * j + np.array(root, dtype=float)


def capsule_cloud(sk: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) float32 points on the surfaces of capsules (radii ``RADII``) around the bones of ``sk``."""
    length = np.linalg.norm(sk[BONES[:, 1]] - sk[BONES[:, 0]], axis=1)
    area = RADII * (length + 1e-3)
    b = rng.choice(len(BONES), size=n, p=area / area.sum())
    a, c, r = sk[BONES[b, 0]], sk[BONES[b, 1]], RADII[b][:, None]
    u = c - a
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    ref = np.where(np.abs(u[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]])
    v1 = np.cross(u, ref); v1 /= np.linalg.norm(v1, axis=1, keepdims=True)
    v2 = np.cross(u, v1)
    th = rng.uniform(0, 2 * np.pi, n)[:, None]
    s = rng.uniform(0, 1, n)[:, None]
    return (a + s * (c - a) + r * (np.cos(th) * v1 + np.sin(th) * v2)).astype(np.float32)


def capsule_motion(joints: np.ndarray, n: int, seed: int = 0, *, colors: bool = False, fps: float = 30,
                   **kw) -> Motion:
    """A motion of skeletons ``joints`` (F, 20, 3) with ``n`` capsule points a frame, drawn frame by
    frame from ``default_rng(seed)`` (then random colours from the same generator when ``colors``);
    ``kw`` goes to ``Motion.from_joints`` (name, ...)."""
    rng = np.random.default_rng(seed)
    clouds = [capsule_cloud(sk, n, rng) for sk in joints]
    offsets = np.concatenate([[0], np.cumsum([len(c) for c in clouds])]).astype(np.int64)
    points = np.concatenate(clouds)
    col = rng.integers(0, 255, size=points.shape, dtype=np.uint8) if colors else None
    return Motion.from_joints(joints, fps, points=points, point_offsets=offsets, colors=col, **kw)
