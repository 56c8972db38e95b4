"""Cloud/skeleton fit error (DESIGN.md section 4.6, the paper's 4.4).

Kinect estimates the skeleton from the depth cloud, so the two disagree, sometimes badly.
The **fit error** of a frame is the mean, over its cloud points, of the distance from each point
to the nearest joint of the frame's skeleton (the paper), or optionally to the nearest bone
segment (``distance="bone"``: limbs are segments, not beads, so a correct skeleton scores lower
and a wrong one stands out more). Repair by exemplars, which uses it, is ``fitting``.

Speed. Every distance runs in numba kernels (``fit_kernels``), parallel over frames (or
frame/exemplar pairs). The fit error of a frame is estimated on at most ``fit_points`` points
taken at an even stride through the cloud (depth clouds are stored in raster order, so a stride
is an even spatial sample); at the default 4,096 of 20,000 points the mean moves by about a
millimetre, far below the 0.1 m threshold. Set ``fit_points=0`` for the exact mean over every
point.
"""

from __future__ import annotations

import numpy as np

from kinegraph.motion.clouds.fit_kernels import fit_grid_kernel, fit_pairs_kernel
from kinegraph.motion.joints import KINECT_V1_BONES
from kinegraph.motion.params.clouds import DISTANCES
from kinegraph.motion.types import Motion

__all__ = [
    "fit_errors",
    "fit_error_pairs",
    "fit_error_to_skeletons",
    "bones_for",
    "joint_mask",
]


def bones_for(motion: Motion) -> np.ndarray:
    """(B, 2) int64 bone index pairs of a motion's joint set (Kinect v1 only).

    Raises ``ValueError`` for other joint sets: convert with ``Motion.to_kinect_v1()`` first.
    """
    if motion.joint_set != "kinect_v1":
        raise ValueError(
            f"bone distances need Kinect v1 skeletons, motion {motion.name!r} has {motion.joint_set!r}; "
            "convert it with motion.to_kinect_v1()"
        )
    return np.asarray(KINECT_V1_BONES, dtype=np.int64)


def joint_mask(motion: Motion) -> np.ndarray:
    """(F, J) bool: joints usable for distances (tracked or inferred, in a valid frame)."""
    return (motion.joint_conf > 0) & motion.valid[:, None]


def _check_cloud(motion: Motion) -> None:
    if not motion.has_cloud:
        raise ValueError(f"motion {motion.name!r} has no point cloud; fit errors need one")


def fit_error_pairs(
    motion: Motion,
    frames: np.ndarray,
    skeletons: np.ndarray,
    masks: np.ndarray | None = None,
    *,
    distance: str = "joint",
    max_points: int = 4096,
    shifts: np.ndarray | None = None,
) -> np.ndarray:
    """Fit error of frame clouds of ``motion`` against arbitrary skeletons.

    Parameters
    ----------
    motion : Motion
        Motion with a cloud; only its points are read.
    frames : ndarray of shape (M,), int
        Frame whose cloud is measured, per pair.
    skeletons : ndarray of shape (M, J, 3)
        Skeleton measured against, per pair.
    masks : ndarray of shape (M, J), bool, optional
        Joints to use per pair (default: all).
    distance : {"joint", "bone"}
        Nearest joint (paper) or nearest bone segment (Kinect v1 bones).
    max_points : int
        At most this many points per cloud, at an even stride; 0 = all.
    shifts : ndarray of shape (M, 3), optional
        Translation added to each skeleton before measuring.

    Returns
    -------
    ndarray of shape (M,), float64
        Mean point-to-skeleton distance (m); NaN for empty clouds or skeletons with no usable joint.
    """
    _check_cloud(motion)
    if distance not in DISTANCES:
        raise ValueError(f"distance must be one of {DISTANCES}, got {distance!r}")
    frames = np.ascontiguousarray(frames, dtype=np.int64)
    skels = np.ascontiguousarray(skeletons, dtype=np.float32)
    if skels.ndim != 3 or skels.shape[0] != frames.shape[0] or skels.shape[2] != 3:
        raise ValueError(f"skeletons must have shape ({frames.shape[0]}, J, 3), got {skels.shape}")
    if frames.size and (frames.min() < 0 or frames.max() >= motion.n_frames):
        raise ValueError(f"frames must be in 0..{motion.n_frames - 1}")
    M, J = skels.shape[:2]
    masks = np.ones((M, J), dtype=np.bool_) if masks is None else np.ascontiguousarray(masks, dtype=np.bool_)
    shifts = np.zeros((M, 3), dtype=np.float32) if shifts is None else np.ascontiguousarray(shifts, dtype=np.float32)
    use_bones = distance == "bone"
    bones = bones_for(motion) if use_bones else np.zeros((0, 2), dtype=np.int64)
    if M == 0:
        return np.zeros(0, dtype=np.float64)
    return fit_pairs_kernel(motion.points, motion.point_offsets, frames, skels, masks, shifts,
                             int(max_points), bones, use_bones)


def fit_errors(motion: Motion, *, distance: str = "joint", max_points: int = 4096) -> np.ndarray:
    """Fit error of every frame of a motion against its own skeleton.

    Parameters
    ----------
    motion : Motion
        Motion with a cloud.
    distance : {"joint", "bone"}
        Nearest joint (paper) or nearest bone segment.
    max_points : int
        At most this many points per frame (even stride); 0 = all points (exact).

    Returns
    -------
    ndarray of shape (F,), float64
        Mean distance (m) from the frame's points to its skeleton; NaN where the frame has no
        skeleton (invalid) or no points.
    """
    _check_cloud(motion)
    F = motion.n_frames
    frames = np.arange(F, dtype=np.int64)
    out = fit_error_pairs(motion, frames, motion.joints, joint_mask(motion), distance=distance, max_points=max_points)
    out[~motion.valid] = np.nan
    return out


def fit_error_to_skeletons(
    cloud: np.ndarray, skeletons: np.ndarray, masks: np.ndarray | None = None, *, distance: str = "joint",
    bones: np.ndarray | None = None,
) -> np.ndarray:
    """Fit error of one cloud against many skeletons (exact: every given point is used).

    Parameters
    ----------
    cloud : ndarray of shape (P, 3)
    skeletons : ndarray of shape (S, J, 3)
    masks : ndarray of shape (S, J), bool, optional
    distance : {"joint", "bone"}
    bones : ndarray of shape (B, 2), int, optional
        Bones for ``distance="bone"`` (default: Kinect v1 bones).

    Returns
    -------
    ndarray of shape (S,), float64
    """
    cloud = np.ascontiguousarray(cloud, dtype=np.float32)
    skels = np.ascontiguousarray(skeletons, dtype=np.float32)
    if cloud.ndim != 2 or cloud.shape[1] != 3:
        raise ValueError(f"cloud must have shape (P, 3), got {cloud.shape}")
    if skels.ndim != 3 or skels.shape[2] != 3:
        raise ValueError(f"skeletons must have shape (S, J, 3), got {skels.shape}")
    S, J = skels.shape[:2]
    masks = np.ones((S, J), dtype=np.bool_) if masks is None else np.ascontiguousarray(masks, dtype=np.bool_)
    use_bones = distance == "bone"
    if use_bones and bones is None:
        bones = np.asarray(KINECT_V1_BONES, dtype=np.int64)
    bones = np.zeros((0, 2), dtype=np.int64) if bones is None else np.ascontiguousarray(bones, dtype=np.int64)
    return fit_grid_kernel(cloud[None], np.zeros((1, 3), np.float32), skels, masks,
                            np.zeros((S, 3), np.float32), bones, use_bones)[0]
