"""The synthetic actor's body (``actor``): capsules and ellipsoids sized and posed from a Kinect v1 skeleton.

The body is sized once per motion from the skeleton's bone lengths (the median over valid
frames, so Kinect's 2.5-15 % bone-length noise does not make the body pulse: ``Body``,
``body_from_joints``, ``rechain``) and posed in every frame from that frame's joints
(``pose_body``, giving the ``Primitives`` the ray caster takes).

Body parts (``PART_NAMES``) index ``PART_COLORS``; joints use the Kinect v1 order
(``kinegraph.motion.joints.KINECT_V1_NAMES``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from kinegraph.motion.joints import KINECT_V1_BONES
from kinegraph.motion.types import Motion


# Kinect v1 joint indices used below
HC, SP, SC, HEAD = 0, 1, 2, 3
SL, EL, WL, HL = 4, 5, 6, 7
SR, ER, WR, HR = 8, 9, 10, 11
HIPL, KL, AL, FL = 12, 13, 14, 15
HIPR, KR, AR, FR = 16, 17, 18, 19

PART_NAMES = (
    "head", "torso", "pelvis",
    "upper_arm_left", "forearm_left", "hand_left",
    "upper_arm_right", "forearm_right", "hand_right",
    "thigh_left", "shin_left", "foot_left",
    "thigh_right", "shin_right", "foot_right",
)
#: One RGB colour per body part (uint8), for ``Motion.colors``.
PART_COLORS = np.array([
    (240, 200, 160), (70, 110, 190), (60, 70, 120),
    (220, 90, 60), (240, 140, 60), (250, 200, 70),
    (60, 170, 90), (90, 200, 140), (150, 230, 170),
    (170, 80, 160), (200, 120, 200), (230, 170, 230),
    (60, 150, 200), (100, 190, 230), (160, 220, 250),
], dtype=np.uint8)

#: Reference Kinect v1 skeleton size: HipCenter-Spine + Spine-ShoulderCenter +
#: ShoulderCenter-Head + mean thigh + mean shin, metres (medians of MSRC-12 P1_1_1_p06).
REFERENCE_SIZE_M = 0.070 + 0.346 + 0.169 + 0.490 + 0.375


@dataclass(frozen=True)
class BodyShape:
    """Thickness of the body parts for a person of the reference size (scaled per skeleton).

    The paper has no body model; these are adult averages.  Lengths come from the skeleton.
    """

    head_width: float = 0.080  # m; head semi-axis left-right
    head_height: float = 0.110  # m; head semi-axis along the neck
    head_depth: float = 0.095  # m; head semi-axis front-back
    neck_radius: float = 0.050  # m; capsule from ShoulderCenter half way to Head
    chest_width: float = 0.95  # share of the shoulder-joint distance spanned by the chest
    chest_depth: float = 0.105  # m; chest semi-axis front-back
    shoulder_radius: float = 0.055  # m; capsule joining the two shoulder joints
    belly_width: float = 0.150  # m; abdomen semi-axis left-right
    belly_depth: float = 0.100  # m; abdomen semi-axis front-back
    pelvis_below_hip_center: float = 0.06  # m; how far the pelvis reaches below HipCenter
    upper_arm_radius: float = 0.045  # m
    forearm_radius: float = 0.036  # m
    hand_radius: float = 0.030  # m
    hand_extension: float = 0.6  # the hand capsule runs past the Hand joint by this share of wrist-hand
    thigh_radius: float = 0.070  # m
    shin_radius: float = 0.050  # m
    foot_radius: float = 0.035  # m


@dataclass(frozen=True)
class Body:
    """A body sized for one skeleton.

    Attributes
    ----------
    bone_lengths : ndarray of shape (19,), float64
        Median length of each ``KINECT_V1_BONES`` bone over the valid frames, metres.
    scale : float
        Skeleton size relative to ``REFERENCE_SIZE_M`` (scales the thicknesses).
    shape : BodyShape
        Thickness at the reference size.
    """

    bone_lengths: np.ndarray
    scale: float
    shape: BodyShape = field(default_factory=BodyShape)

    @classmethod
    def from_motion(cls, motion: Motion, shape: BodyShape | None = None) -> "Body":
        """Size a body from a Kinect v1 motion's valid frames."""
        return body_from_joints(v1_joints(motion), motion.valid, shape)


class Primitives(NamedTuple):
    """A posed body: capsules and ellipsoids in camera space (shapes as ``raycast`` takes)."""

    cap_a: np.ndarray
    cap_b: np.ndarray
    cap_r: np.ndarray
    cap_part: np.ndarray
    ell_c: np.ndarray
    ell_R: np.ndarray
    ell_s: np.ndarray
    ell_part: np.ndarray


# ---------------------------------------------------------------------------- sizing, posing
def v1_joints(motion: Motion) -> np.ndarray:
    if not isinstance(motion, Motion):
        raise TypeError(f"expected a Motion, got {type(motion).__name__}")
    m = motion.to_kinect_v1()
    if not m.valid.any():
        raise ValueError(f"motion {motion.name!r} has no valid frame: the actor needs a skeleton to pose")
    present = m.joint_present
    if not present.all():
        from kinegraph.motion.joints import KINECT_V1_NAMES
        missing = [KINECT_V1_NAMES[i] for i in np.flatnonzero(~present)]
        raise ValueError(f"the actor needs all 20 Kinect v1 joints; motion {motion.name!r} lacks {missing}")
    return m.joints


def body_from_joints(joints: np.ndarray, valid: np.ndarray | None = None, shape: BodyShape | None = None) -> Body:
    """Size a body from the median bone lengths of the valid frames.

    Parameters
    ----------
    joints : ndarray of shape (F, 20, 3)
        Kinect v1 joints, metres.
    valid : ndarray of shape (F,), bool, optional
        Frames to use (default: frames whose joints are not all zero).
    """
    j = np.asarray(joints, dtype=np.float64)
    if j.ndim != 3 or j.shape[1:] != (20, 3):
        raise ValueError(f"joints must have shape (F, 20, 3) (Kinect v1), got {j.shape}")
    if valid is None:
        valid = np.abs(j).sum(axis=(1, 2)) > 0
    valid = np.asarray(valid, dtype=bool)
    if not valid.any():
        raise ValueError("no valid frame to size the body from; the motion has no skeleton")
    jv = j[valid]
    bones = np.array(KINECT_V1_BONES)
    lengths = np.median(np.linalg.norm(jv[:, bones[:, 1]] - jv[:, bones[:, 0]], axis=-1), axis=0)
    lk = dict(zip(map(tuple, bones.tolist()), lengths))
    size = lk[(0, 1)] + lk[(1, 2)] + lk[(2, 3)] + 0.5 * (lk[(12, 13)] + lk[(16, 17)]) + 0.5 * (lk[(13, 14)] + lk[(17, 18)])
    scale = float(np.clip(size / REFERENCE_SIZE_M, 0.4, 1.6))
    return Body(bone_lengths=lengths, scale=scale, shape=shape or BodyShape())


def rechain(body: Body, joints: np.ndarray) -> np.ndarray:
    """Skeleton with the body's median bone lengths, pointing along the frame's bones.

    Parameters
    ----------
    joints : ndarray of shape (20, 3)
        One frame's joints.

    Returns
    -------
    ndarray of shape (20, 3), float64
        HipCenter stays; every other joint is its parent plus the median bone length along
        the frame's bone direction (the frame's offset when a bone has zero length).
    """
    j = np.asarray(joints, dtype=np.float64)
    out = j.copy()
    for (a, b), length in zip(KINECT_V1_BONES, body.bone_lengths):
        d = j[b] - j[a]
        n = np.linalg.norm(d)
        out[b] = out[a] + (d * (length / n) if n > 1e-9 else d)
    return out


def _unit(v: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v)
    return v / n if n > 1e-9 else fallback


def _frame(up: np.ndarray, side: np.ndarray) -> np.ndarray:
    """Rows (side, up, front) of an orthonormal frame with ``up`` exact."""
    up = _unit(up, np.array([0.0, 1.0, 0.0]))
    side = side - up * np.dot(side, up)
    side = _unit(side, np.cross(up, [0.0, 0.0, 1.0]) if abs(up[2]) < 0.9 else np.array([1.0, 0.0, 0.0]))
    front = np.cross(side, up)
    return np.stack([side, up, front])


def pose_body(body: Body, joints: np.ndarray) -> Primitives:
    """Place the body's capsules and ellipsoids on one frame's joints.

    Parameters
    ----------
    joints : ndarray of shape (20, 3)
        The (possibly re-chained) Kinect v1 joints of the frame, metres, camera space.
    """
    s = body.scale
    b = body.shape
    j = np.asarray(joints, dtype=np.float64)
    caps: list[tuple[np.ndarray, np.ndarray, float, int]] = []
    ells: list[tuple[np.ndarray, np.ndarray, np.ndarray, int]] = []
    P = {n: i for i, n in enumerate(PART_NAMES)}

    up_torso = _unit(j[SC] - j[HC], np.array([0.0, 1.0, 0.0]))
    side_sh = j[SR] - j[SL]
    side_hip = j[HIPR] - j[HIPL]
    # chest: from Spine to ShoulderCenter, as wide as the shoulders
    chest_len = np.linalg.norm(j[SC] - j[SP])
    R_chest = _frame(j[SC] - j[SP], side_sh)
    shoulder_w = np.linalg.norm(side_sh)
    c_chest = j[SP] + 0.55 * (j[SC] - j[SP])
    ells.append((c_chest, R_chest,
                 np.array([max(0.5 * b.chest_width * shoulder_w, 0.06 * s), 0.55 * chest_len + 0.02 * s, b.chest_depth * s]),
                 P["torso"]))
    # abdomen and pelvis: from below HipCenter up to the middle of the chest
    R_pel = _frame(up_torso, side_hip + side_sh)
    bottom = j[HC] - up_torso * b.pelvis_below_hip_center * s
    top = j[SP] + 0.35 * (j[SC] - j[SP])
    hip_w = np.linalg.norm(side_hip)
    ells.append((0.5 * (bottom + top), R_pel,
                 np.array([max(b.belly_width * s, 0.5 * hip_w + b.thigh_radius * s * 0.9),
                           0.5 * np.linalg.norm(top - bottom) + 0.02 * s, b.belly_depth * s]),
                 P["pelvis"]))
    caps.append((j[SL], j[SR], b.shoulder_radius * s, P["torso"]))
    # neck and head
    caps.append((j[SC], j[SC] + 0.5 * (j[HEAD] - j[SC]), b.neck_radius * s, P["head"]))
    R_head = _frame(j[HEAD] - j[SC], side_sh)
    ells.append((j[HEAD], R_head, np.array([b.head_width, b.head_height, b.head_depth]) * s, P["head"]))
    # limbs
    for side, (sh, el, wr, ha) in (("left", (SL, EL, WL, HL)), ("right", (SR, ER, WR, HR))):
        caps.append((j[sh], j[el], b.upper_arm_radius * s, P[f"upper_arm_{side}"]))
        caps.append((j[el], j[wr], b.forearm_radius * s, P[f"forearm_{side}"]))
        caps.append((j[wr], j[ha] + b.hand_extension * (j[ha] - j[wr]), b.hand_radius * s, P[f"hand_{side}"]))
    for side, (hp, kn, an, ft) in (("left", (HIPL, KL, AL, FL)), ("right", (HIPR, KR, AR, FR))):
        caps.append((j[hp], j[kn], b.thigh_radius * s, P[f"thigh_{side}"]))
        caps.append((j[kn], j[an], b.shin_radius * s, P[f"shin_{side}"]))
        caps.append((j[an], j[ft], b.foot_radius * s, P[f"foot_{side}"]))
    return Primitives(
        cap_a=np.array([c[0] for c in caps], dtype=np.float64),
        cap_b=np.array([c[1] for c in caps], dtype=np.float64),
        cap_r=np.array([c[2] for c in caps], dtype=np.float64),
        cap_part=np.array([c[3] for c in caps], dtype=np.int64),
        ell_c=np.array([e[0] for e in ells], dtype=np.float64),
        ell_R=np.array([e[1] for e in ells], dtype=np.float64),
        ell_s=np.array([e[2] for e in ells], dtype=np.float64),
        ell_part=np.array([e[3] for e in ells], dtype=np.int64),
    )
