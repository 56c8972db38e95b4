"""A Kinect-like synthetic actor: a body of capsules and ellipsoids seen by a depth camera.

The body (``body``: sized once per motion from the skeleton's bone lengths, posed in every frame
from that frame's joints) is ray cast from a virtual Kinect v1 (:mod:`kinegraph.motion.camera`,
the kernel ``actor_raycast``).  The nearest hit per pixel gives self-occlusion; then the
sensor's quantisation, noise and holes are applied, and the visible surface becomes the
frame's cloud (camera space, the skeleton's own frame).

``corruption.corrupt_skeletons`` then makes the "sensor" skeleton disagree with the cloud the
way a Kinect does (a jittering limb, left and right swapped, a limb collapsed onto the torso).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from kinegraph.motion.synth.actor_raycast import raycast
from kinegraph.motion.synth.body import PART_COLORS, Body, BodyShape, Primitives, pose_body, rechain, v1_joints
from kinegraph.motion.camera import DepthCamera, KinectNoise, apply_kinect_depth
from kinegraph.motion.types import Motion


@dataclass(frozen=True)
class RenderParams:
    """How ``render_motion`` turns a skeleton into a Kinect-like cloud."""

    body: BodyShape = field(default_factory=BodyShape)  # body part thickness
    sensor: KinectNoise = field(default_factory=KinectNoise)  # quantisation, noise, holes
    fixed_bone_lengths: bool = True  # pose a skeleton re-chained with the median bone lengths
    downsample: str = "random"  # "random" or "voxel" reduction to points_per_frame
    colors: bool = True  # per-point colour by body part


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
    joints = v1_joints(motion)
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
