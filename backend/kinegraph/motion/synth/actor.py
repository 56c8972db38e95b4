"""A Kinect-like synthetic actor: a body of capsules and ellipsoids seen by a depth camera.

The body is sized once per motion from the skeleton's bone lengths (the median over valid
frames, so Kinect's 2.5-15 % bone-length noise does not make the body pulse), posed in every
frame from that frame's joints, and ray cast from a virtual Kinect v1
(:mod:`kinegraph.motion.camera`).  The nearest hit per pixel gives self-occlusion; then the
sensor's quantisation, noise and holes are applied, and the visible surface becomes the
frame's cloud (camera space, the skeleton's own frame).

``corrupt_skeletons`` then makes the "sensor" skeleton disagree with the cloud the way a
Kinect does (a jittering limb, left and right swapped, a limb collapsed onto the torso).

Body parts (``PART_NAMES``) index ``PART_COLORS``; joints use the Kinect v1 order
(``kinegraph.motion.joints.KINECT_V1_NAMES``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from kinegraph.motion.synth.actor_raycast import raycast
from kinegraph.motion.camera import DepthCamera, KinectNoise, apply_kinect_depth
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

#: Limbs as (root joint, joints beyond it), for corruption.
LIMBS = {
    "arm_left": (SL, (EL, WL, HL)),
    "arm_right": (SR, (ER, WR, HR)),
    "leg_left": (HIPL, (KL, AL, FL)),
    "leg_right": (HIPR, (KR, AR, FR)),
}
#: Left/right joint pairs of the arms and of the legs.
MIRROR_PAIRS = {
    "arms": ((SL, SR), (EL, ER), (WL, WR), (HL, HR)),
    "legs": ((HIPL, HIPR), (KL, KR), (AL, AR), (FL, FR)),
}
CORRUPTION_KINDS = ("jitter", "swap", "collapse")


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
class RenderParams:
    """How ``render_motion`` turns a skeleton into a Kinect-like cloud."""

    body: BodyShape = field(default_factory=BodyShape)  # body part thickness
    sensor: KinectNoise = field(default_factory=KinectNoise)  # quantisation, noise, holes
    fixed_bone_lengths: bool = True  # pose a skeleton re-chained with the median bone lengths
    downsample: str = "random"  # "random" or "voxel" reduction to points_per_frame
    colors: bool = True  # per-point colour by body part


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
        return body_from_joints(_v1_joints(motion), motion.valid, shape)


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
def _v1_joints(motion: Motion) -> np.ndarray:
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


def render_depth(prims: Primitives, camera: DepthCamera) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Clean depth image of a posed body (exact nearest hits, no sensor artefacts).

    Returns
    -------
    depth : ndarray of shape (H, W), float32
        Metres, 0 where the ray misses the body.
    part : ndarray of shape (H, W), int8
        Index into ``PART_NAMES``, -1 where missed.
    cos_incidence : ndarray of shape (H, W), float32
    """
    rx, ry = camera.ray_directions()
    return raycast(prims.cap_a, prims.cap_b, prims.cap_r, prims.cap_part,
                   prims.ell_c, prims.ell_R, prims.ell_s, prims.ell_part,
                   rx, ry, float(camera.fx), float(camera.fy), float(camera.cx), float(camera.cy))


# ---------------------------------------------------------------------------- clouds
def _downsample(points: np.ndarray, n: int, how: str, rng: np.random.Generator) -> np.ndarray:
    """Indices of at most ``n`` points chosen at random or one per voxel."""
    Q = points.shape[0]
    if Q <= n:
        return np.arange(Q)
    if how == "random":
        return np.sort(rng.choice(Q, size=n, replace=False))
    # voxel: grow the voxel until at most ~n voxels are occupied, keep one point per voxel
    lo = points.min(axis=0)
    ext = float(np.prod(np.maximum(points.max(axis=0) - lo, 1e-3)))
    size = (ext / n) ** (1 / 3) * 0.5
    for _ in range(20):
        keys = np.floor((points - lo) / size).astype(np.int64)
        _, first = np.unique(keys[:, 0] * 73856093 ^ keys[:, 1] * 19349663 ^ keys[:, 2] * 83492791, return_index=True)
        if len(first) <= n:
            return np.sort(first)
        size *= max(1.05, (len(first) / n) ** 0.5)
    return np.sort(rng.choice(first, size=n, replace=False))


def render_frame(
    body: Body,
    joints: np.ndarray,
    camera: DepthCamera,
    rng: np.random.Generator,
    *,
    params: RenderParams | None = None,
    points_per_frame: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """One frame's visible-surface cloud as a Kinect v1 would capture it.

    Parameters
    ----------
    body : Body
        Sized body (``Body.from_motion``).
    joints : ndarray of shape (20, 3)
        The frame's Kinect v1 joints, metres, camera space.
    camera : DepthCamera
    rng : numpy.random.Generator
        Noise, holes and downsampling draw from it.
    params : RenderParams, optional
    points_per_frame : int, optional
        Keep at most this many points (``params.downsample``: random or voxel).

    Returns
    -------
    points : ndarray of shape (Q, 3), float32
        Camera space, metres.
    part : ndarray of shape (Q,), int8
        Body part of each point (index into ``PART_NAMES``).
    """
    params = params or RenderParams()
    j = rechain(body, joints) if params.fixed_bone_lengths else np.asarray(joints, dtype=np.float64)
    depth, part, cosi = render_depth(pose_body(body, j), camera)
    depth = apply_kinect_depth(depth, camera, params.sensor, rng, cos_incidence=cosi)
    pts, pix = camera.deproject(depth)
    prt = part.reshape(-1)[pix]
    if points_per_frame is not None and pts.shape[0] > points_per_frame:
        keep = _downsample(pts, int(points_per_frame), params.downsample, rng)
        pts, prt = pts[keep], prt[keep]
    return pts, prt


def stage_before_camera(motion: Motion, *, distance_m: float = 2.5, sensor_height_m: float = 0.9) -> Motion:
    """A world-space motion (BVH mocap, floor near y = 0) moved to where a Kinect would see it.

    ``render_motion`` takes camera-space skeletons (z = distance from the sensor, y up through
    the sensor); a mocap take is in its studio's frame, around z = 0, so rendered as it is the
    person stands at the camera and the cloud is nearly empty. This translates the whole take
    (never rotates it, the figure keeps its facing): the mean root position goes to x = 0,
    z = ``distance_m``, and the floor to y = -``sensor_height_m``.

    Parameters
    ----------
    motion : Motion
        Any joint set; not modified.
    distance_m : float
        Distance of the take's mean root position from the sensor (Kinect v1 works 0.8-4 m).
    sensor_height_m : float
        Height of the sensor above the floor.

    Returns
    -------
    Motion
        Joints (F, J, 3) translated; frames without a skeleton keep their zero rows.
    """
    if not (np.isfinite(distance_m) and distance_m > 0 and np.isfinite(sensor_height_m)):
        raise ValueError(f"distance_m must be a positive distance and sensor_height_m finite, got {distance_m}, {sensor_height_m}")
    tracked = (motion.joint_conf > 0) & motion.valid[:, None]
    if not tracked.any():
        raise ValueError(f"motion {motion.name!r} has no tracked joint to place before the camera")
    pts = motion.joints[tracked].astype(np.float64)  # (K, 3) every tracked joint of every frame
    root = motion.joints[:, 0][tracked[:, 0]] if tracked[:, 0].any() else pts
    floor = float(np.percentile(pts[:, 1], 1))  # the feet, robust to a stray joint
    shift = np.array([-root[:, 0].mean(), -sensor_height_m - floor, distance_m - root[:, 2].mean()], np.float32)
    joints = np.where(tracked[..., None], motion.joints + shift, motion.joints).astype(np.float32)
    return motion.replace(joints=joints, meta={**motion.meta, "staged_shift_m": [round(float(x), 4) for x in shift]})


def render_motion(
    motion: Motion,
    *,
    camera: DepthCamera | None = None,
    points_per_frame: int | None = None,
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
    params: RenderParams | None = None,
) -> Motion:
    """A copy of ``motion`` with a Kinect-like cloud rendered from its skeleton.

    Parameters
    ----------
    motion : Motion
        Kinect v1 skeleton (other joint sets are mapped to it; all 20 joints are needed).
        Not modified.
    camera : DepthCamera, optional
        Default ``DepthCamera.kinect_v1("640x480")``.
    points_per_frame : int, optional
        At most this many points per frame (all visible pixels when None).
    seed : int
        Frame f draws its noise from ``default_rng([seed, f])``: the same seed gives the same
        clouds, frame by frame, whatever else is rendered.
    progress : callable(done, total), optional
        Called after each frame.
    params : RenderParams, optional

    Returns
    -------
    Motion
        Same skeleton, with ``points`` / ``point_offsets`` (and ``colors``), ``intrinsics`` of
        the camera, and ``meta["actor"]`` describing the render.  Invalid frames get no points.
    """
    camera = camera or DepthCamera.kinect_v1()
    params = params or RenderParams()
    if params.downsample not in ("random", "voxel"):
        raise ValueError(f"downsample must be 'random' or 'voxel', got {params.downsample!r}")
    if points_per_frame is not None and (int(points_per_frame) != points_per_frame or points_per_frame < 1):
        raise ValueError(f"points_per_frame must be a positive integer or None, got {points_per_frame!r}")
    joints = _v1_joints(motion)
    body = Body.from_motion(motion, params.body)
    F = motion.n_frames
    clouds: list[np.ndarray] = []
    parts: list[np.ndarray] = []
    for f in range(F):
        if motion.valid[f]:
            rng = np.random.default_rng([int(seed), f])
            pts, prt = render_frame(body, joints[f], camera, rng, params=params, points_per_frame=points_per_frame)
        else:
            pts, prt = np.zeros((0, 3), np.float32), np.zeros(0, np.int8)
        clouds.append(pts)
        parts.append(prt)
        if progress is not None:
            progress(f + 1, F)
    offsets = np.zeros(F + 1, dtype=np.int64)
    offsets[1:] = np.cumsum([c.shape[0] for c in clouds])
    points = np.concatenate(clouds).astype(np.float32) if F else np.zeros((0, 3), np.float32)
    part_all = np.concatenate(parts)
    colors = PART_COLORS[part_all] if params.colors else None
    meta = {**motion.meta, "actor": {
        "seed": int(seed), "points_per_frame": points_per_frame, "body_scale": body.scale,
        "bone_lengths": [float(x) for x in body.bone_lengths], "downsample": params.downsample,
        "noise": params.sensor.noise, "quantize": params.sensor.quantize,
    }}
    out = motion.replace(points=points, point_offsets=offsets, colors=colors,
                         intrinsics=camera.intrinsics, sensor=motion.sensor or "synthetic",
                         meta=meta)
    out.validate()
    return out


def body_for_skeleton(
    motion: Motion,
    *,
    points_per_frame: int | None = 10_000,
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
    cancel: Callable[[], bool] | None = None,
) -> Motion:
    """A copy of a skeleton-only ``motion`` with the synthetic actor's cloud, its skeleton unchanged.

    What the server gives an uploaded take without a cloud (``render_body`` job) and what
    ``kinegraph render`` does, except that the skeleton stays as read: any joint set the actor can
    pose (one that maps to all 20 Kinect v1 joints) keeps its own joints, and a mocap take (sensor
    ``"mocap"``) is rendered where a Kinect would see it (``stage_before_camera``) and its cloud moved
    back to the take's own space.

    Parameters
    ----------
    motion : Motion
        Not modified.
    points_per_frame : int or None
        At most this many points per frame (all visible pixels when None).
    seed : int
        Noise seed (``render_motion``).
    progress : callable(done, total), optional
        Called after each frame.
    cancel : callable() -> bool, optional
        Checked after each frame; True stops with :class:`kinegraph.motion.cancel.Cancelled`.

    Returns
    -------
    Motion
        ``points`` (P, 3), ``point_offsets`` (F+1,), ``colors`` (P, 3) of the body parts, and
        ``meta["actor"]`` describing the render, ``meta["cloud"] = "synthetic"``.
    """
    from kinegraph.motion.cancel import check

    staged = stage_before_camera(motion) if motion.sensor == "mocap" else motion
    shift = np.asarray(staged.meta.get("staged_shift_m", [0.0, 0.0, 0.0]), np.float32) if staged is not motion else None

    def step(done: int, total: int) -> None:
        check(cancel, f"rendering the body (frame {done} of {total})")
        if progress is not None:
            progress(done, total)

    rendered = render_motion(staged, points_per_frame=points_per_frame, seed=seed, progress=step)
    points = rendered.points if shift is None else (rendered.points - shift).astype(np.float32)
    out = motion.replace(points=points, point_offsets=rendered.point_offsets, colors=rendered.colors,
                         meta={**motion.meta, "actor": rendered.meta["actor"], "cloud": "synthetic"})
    out.validate()
    return out


# ---------------------------------------------------------------------------- corruption
def _draw_corruption(kind: str, rng: np.random.Generator) -> dict:
    """What a corruption of ``kind`` does (which limb, how far): fixed over a run of frames."""
    if kind == "jitter":
        limb = ("arm_left", "arm_right", "leg_left", "leg_right")[rng.integers(4)]
        # a limb thrown off by 15-35 cm, growing towards its end, as when tracking slips
        amp = rng.uniform(0.15, 0.35)
        direction = rng.standard_normal(3)
        direction /= np.linalg.norm(direction)
        return {"kind": kind, "detail": limb, "amp": amp, "direction": direction}
    if kind == "swap":
        return {"kind": kind, "detail": ("arms", "legs")[rng.integers(2)]}
    if kind == "collapse":
        return {"kind": kind, "detail": ("arm_left", "arm_right", "leg_left", "leg_right")[rng.integers(4)]}
    raise ValueError(f"unknown corruption kind {kind!r}; choose from {CORRUPTION_KINDS}")


def _apply_corruption(j: np.ndarray, spec: dict, rng: np.random.Generator) -> tuple[np.ndarray, list[int]]:
    """One frame's joints corrupted as ``spec`` says; returns (joints, touched joints)."""
    out = j.copy()
    kind = spec["kind"]
    if kind == "jitter":
        _, chain = LIMBS[spec["detail"]]
        for k, jj in enumerate(chain):
            out[jj] = j[jj] + spec["direction"] * spec["amp"] * (k + 1) / len(chain) + rng.standard_normal(3) * 0.03
        return out, list(chain)
    if kind == "swap":
        touched = []
        for a, b in MIRROR_PAIRS[spec["detail"]]:
            out[a], out[b] = j[b].copy(), j[a].copy()
            touched += [a, b]
        return out, touched
    root, chain = LIMBS[spec["detail"]]
    target = j[SP] if spec["detail"].startswith("arm") else j[HC]
    for k, jj in enumerate(chain):
        w = (k + 1) / (len(chain) + 1)
        out[jj] = j[root] + w * (target - j[root]) + rng.standard_normal(3) * 0.01
    return out, list(chain)


def _runs(valid: np.ndarray, n: int, run_frames: tuple[int, int], rng: np.random.Generator) -> list[list[int]]:
    """``n`` valid frames in runs of consecutive valid frames, run lengths in ``run_frames``."""
    valid_idx = np.flatnonzero(valid)
    lo, hi = run_frames
    if hi == 1:
        return [[int(f)] for f in np.sort(rng.choice(valid_idx, size=n, replace=False))] if n else []
    free = valid.copy()
    runs: list[list[int]] = []
    count = 0
    while count < n:
        length = min(int(rng.integers(lo, hi + 1)), n - count)
        while True:
            # starts of `length` consecutive free frames (a shorter run only when none is left)
            window = np.convolve(free.astype(np.int64), np.ones(length, dtype=np.int64), mode="valid")
            starts = np.flatnonzero(window == length)
            if len(starts) or length == 1:
                break
            length -= 1
        f = int(rng.choice(starts))
        run = list(range(f, f + length))
        free[f : f + length] = False
        runs.append(run)
        count += length
    return sorted(runs)


def corrupt_skeletons(
    motion: Motion,
    share: float = 0.1,
    *,
    seed: int = 0,
    kinds: Sequence[str] = CORRUPTION_KINDS,
    run_frames: tuple[int, int] = (1, 1),
    camera: DepthCamera | None = None,
    points_per_frame: int | None = None,
    params: RenderParams | None = None,
) -> tuple[Motion, np.ndarray, np.ndarray]:
    """Corrupt the "sensor" skeleton in a share of frames, keeping the cloud of the true body.

    Kinect estimates its skeleton from the depth image and sometimes gets it wrong while the
    cloud is right.  This reproduces that: the cloud stays (or is rendered from the **true**
    skeleton when the motion has none yet), and in ``round(share * valid frames)`` frames chosen
    at random the skeleton is corrupted by one of ``kinds``:

    - ``"jitter"``: one limb thrown 15-35 cm off, growing towards its end;
    - ``"swap"``: left and right arms (or legs) exchanged;
    - ``"collapse"``: a limb folded onto the torso (its joints marked "inferred", conf 1).

    Parameters
    ----------
    motion : Motion
        The true motion (Kinect v1, all 20 joints).  Not modified.
    share : float
        Share of valid frames to corrupt, in [0, 1].
    seed : int
    kinds : sequence of str
        Subset of ``("jitter", "swap", "collapse")``; each run of corrupted frames draws one.
    run_frames : (int, int)
        Shortest and longest run of consecutive corrupted frames (a real Kinect keeps a wrong
        limb for several frames); ``(1, 1)``: isolated frames.  A run keeps its kind and limb.
    camera, points_per_frame, params
        Passed to ``render_motion`` when the motion has no cloud yet.

    Returns
    -------
    corrupted_motion : Motion
        Sensor skeleton; cloud of the true body; ``meta["corruption"]`` lists the frames,
        their kinds and the true joints of those frames.
    corrupted : ndarray of shape (F,), bool
    true_joints : ndarray of shape (F, J, 3), float32
        The skeleton before corruption (a copy).
    """
    if not isinstance(share, (int, float)) or not 0.0 <= share <= 1.0:
        raise ValueError(f"share must be a number in [0, 1], got {share!r}")
    kinds = tuple(kinds)
    if not kinds:
        raise ValueError(f"kinds is empty; choose from {CORRUPTION_KINDS}")
    bad = [k for k in kinds if k not in CORRUPTION_KINDS]
    if bad:
        raise ValueError(f"unknown corruption kinds {bad}; choose from {CORRUPTION_KINDS}")
    if (len(tuple(run_frames)) != 2 or not all(isinstance(x, (int, np.integer)) for x in run_frames)
            or not 1 <= run_frames[0] <= run_frames[1]):
        raise ValueError(f"run_frames must be two integers 1 <= shortest <= longest, got {run_frames!r}")
    if motion.joint_set != "kinect_v1":
        raise ValueError(f"corrupt_skeletons needs a kinect_v1 motion, got {motion.joint_set!r}; "
                         "convert it with motion.to_kinect_v1() first")
    base = motion if motion.has_cloud else render_motion(
        motion, camera=camera, points_per_frame=points_per_frame, seed=seed, params=params)
    rng = np.random.default_rng([int(seed), 0x5EED])
    n = int(round(share * int(motion.valid.sum())))
    runs = _runs(motion.valid, n, (int(run_frames[0]), int(run_frames[1])), rng)
    true_joints = motion.joints.copy()
    joints = motion.joints.copy()
    conf = motion.joint_conf.copy()
    corrupted = np.zeros(motion.n_frames, dtype=bool)
    records = []
    for r, run in enumerate(runs):
        spec = _draw_corruption(kinds[rng.integers(len(kinds))], rng)
        for f in run:
            joints[f], touched = _apply_corruption(true_joints[f].astype(np.float64), spec, rng)
            if spec["kind"] == "collapse":
                conf[f, touched] = np.minimum(conf[f, touched], 1)
            corrupted[f] = True
            records.append({"frame": int(f), "kind": spec["kind"], "detail": spec["detail"], "run": r,
                            "true_joints": true_joints[f].tolist()})
    records.sort(key=lambda rec: rec["frame"])
    meta = {**base.meta, "corruption": {"seed": int(seed), "share": float(share), "kinds": list(kinds),
                                         "run_frames": [int(run_frames[0]), int(run_frames[1])],
                                         "frames": records}}
    out = base.replace(joints=joints.astype(np.float32), joint_conf=conf, meta=meta)
    out.validate()
    return out, corrupted, true_joints


def true_joints_from_meta(motion: Motion) -> np.ndarray:
    """The uncorrupted skeleton of a motion made by ``corrupt_skeletons`` (from its meta).

    Returns
    -------
    ndarray of shape (F, J, 3), float32
    """
    info = motion.meta.get("corruption")
    if info is None:
        raise ValueError(f"motion {motion.name!r} has no meta['corruption']; it was not made by corrupt_skeletons")
    out = motion.joints.copy()
    for rec in info["frames"]:
        out[rec["frame"]] = np.asarray(rec["true_joints"], dtype=np.float32)
    return out
