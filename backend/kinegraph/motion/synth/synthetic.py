"""Procedural demo motions: a Kinect v1 skeleton doing exercises (skeleton only, no cloud).

The project cannot ship the real recordings, so its out-of-the-box demo uses these.  A
humanoid of a given height (bone lengths as fractions of it, calibrated on the Kinder-Gator
adults) stands at ``position`` in Kinect camera space (metres, y up, z away from the sensor;
``position`` is the hip centre of the standing pose, so the floor is about 0.57 x height
below it), facing the sensor: its left side is at -x, as in Kinect SDK recordings.

A motion is an idle standing head, ``reps`` repetitions of an exercise of period
``period_s``, and an idle tail.  ``meta`` records the truth tests and loop finders can check:
``period_s``, ``period_frames``, ``reps`` and ``active_range`` (first active frame, one past
the last).

With ``noise`` the skeleton looks like Kinect tracking: jitter per joint growing with the
square of the depth, bone lengths varying by a few percent, a slow sway while standing,
occasional dropped frames (invalid, zero joints) and inferred hands/feet, and timestamp jitter.
Everything is deterministic given ``seed``.

Body frame used below: x = the person's right, y = up, z = the person's back (they face -z).
Limb directions are unit vectors from angles: abduction ``a`` raises an arm or leg sideways
(0 = hanging, 90 deg = horizontal, 180 deg = overhead), flexion ``f`` raises it forwards.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import lfilter

from kinegraph.motion.types import Motion

#: Exercises ``synthetic_motion`` can make.
SYNTHETIC_KINDS = ("arm raise", "squat", "wave", "side bend", "march in place")

#: Default (period in seconds, repetitions) per exercise.
DEFAULT_TIMING = {
    "arm raise": (2.5, 4),
    "squat": (3.0, 3),
    "wave": (1.0, 8),
    "side bend": (3.0, 3),
    "march in place": (1.2, 8),
}

# Segment lengths and offsets as fractions of body height, calibrated on Kinder-Gator p565
# (a 1.65 m adult tracked by a Kinect v1).
_SPINE_UP = 0.033  # hip centre -> Spine joint
_CHEST_UP = 0.205  # Spine -> ShoulderCenter
_HEAD_UP = 0.110  # ShoulderCenter -> Head
_SHOULDER = (0.103, -0.075)  # ShoulderCenter -> shoulder (sideways, down)
_UPPER_ARM = 0.164
_FOREARM = 0.137
_HAND = 0.058
_HIP = (0.042, -0.045)  # hip centre -> hip joint (sideways, down)
_THIGH = 0.274
_SHANK = 0.196
_FOOT = (-0.040, -0.018)  # ankle -> foot (down, forward) in the shank's frame

#: Bones (parent, child) whose lengths vary with noise, in Kinect v1 indices.
_BONES = (
    (0, 1), (1, 2), (2, 3), (2, 4), (4, 5), (5, 6), (6, 7), (2, 8), (8, 9), (9, 10), (10, 11),
    (0, 12), (12, 13), (13, 14), (14, 15), (0, 16), (16, 17), (17, 18), (18, 19),
)
#: Phase warp of lifting exercises: the way up takes less time than the way down.
_ASYMMETRY = 0.35
#: Joints Kinect tracks worst (wrists, hands, ankles, feet): more jitter, sometimes inferred.
_EXTREMITIES = (6, 7, 10, 11, 14, 15, 18, 19)


@dataclass(frozen=True)
class SyntheticNoise:
    """How Kinect-like the synthetic tracking is (``noise=True`` uses these defaults)."""

    jitter_m: float = 0.004  # joint jitter (standard deviation) at 2.5 m depth; grows as depth squared
    jitter_corr: float = 0.5  # frame-to-frame correlation of the jitter (0 white .. 1 frozen)
    extremity_gain: float = 1.8  # jitter multiplier for wrists, hands, ankles and feet
    bone_sigma: float = 0.03  # relative standard deviation of bone lengths across frames
    bone_corr: float = 0.95  # frame-to-frame correlation of the bone-length error
    sway_m: float = 0.004  # amplitude of the slow body sway (m)
    sway_hz: float = 0.25  # frequency of the sway (Hz)
    drop_rate: float = 0.008  # probability that a dropout (invalid frames) starts at a frame
    drop_max: int = 3  # longest dropout (frames)
    inferred_rate: float = 0.02  # probability that an extremity is only inferred in a frame
    timestamp_sigma_us: float = 1500.0  # timestamp jitter (standard deviation, microseconds)


def synthetic_motion(
    kind: str,
    *,
    frames: int | None = None,
    reps: int | None = None,
    period_s: float | None = None,
    idle_s: float = 1.5,
    fps: float = 30,
    seed: int = 0,
    noise: bool | SyntheticNoise = True,
    position: tuple[float, float, float] = (0.0, 0.0, 2.5),
    height: float = 1.7,
    name: str | None = None,
) -> Motion:
    """A skeleton doing ``reps`` repetitions of an exercise between idle standing phases.

    Parameters
    ----------
    kind : str
        One of ``SYNTHETIC_KINDS`` ("arm raise", "squat", "wave", "side bend",
        "march in place"); underscores may replace spaces.
    frames : int, optional
        Total frames; default idle head + activity + idle tail.  Extra frames lengthen the tail.
    reps, period_s : int, float, optional
        Repetitions and their period (seconds); defaults per kind in ``DEFAULT_TIMING``.
    idle_s : float
        Standing still before (and, by default, after) the activity, seconds.
    fps : float
        Frame rate.
    seed : int
        Seed of the noise; the same arguments give the same motion.
    noise : bool or SyntheticNoise
        Kinect-like noise (True: ``SyntheticNoise()``); False gives the exact kinematics.
    position : (3,) floats
        Hip centre of the standing pose in camera space (metres).
    height : float
        Body height (metres); bone lengths scale with it.

    Returns
    -------
    Motion
        Kinect v1 joints (F, 20, 3), ``sensor="synthetic"``, ``meta`` with ``kind``,
        ``period_s``, ``period_frames``, ``reps``, ``active_range`` ([start, end) frames),
        ``idle_s``, ``height_m``, ``seed``, ``noise``.
    """
    kind_n = kind.replace("_", " ").strip().lower() if isinstance(kind, str) else kind
    if kind_n not in SYNTHETIC_KINDS:
        raise ValueError(f"unknown synthetic motion {kind!r}; choose one of {SYNTHETIC_KINDS}")
    d_period, d_reps = DEFAULT_TIMING[kind_n]
    period_s = d_period if period_s is None else float(period_s)
    reps = d_reps if reps is None else int(reps)
    if not (np.isfinite(fps) and 1 <= fps <= 240):
        raise ValueError(f"fps must be in [1, 240], got {fps}")
    if not (np.isfinite(period_s) and period_s * fps >= 4):
        raise ValueError(f"period_s={period_s} gives fewer than 4 frames per repetition at {fps} fps; use a longer period")
    if reps < 1:
        raise ValueError(f"reps must be at least 1, got {reps}")
    if not (np.isfinite(idle_s) and idle_s >= 0):
        raise ValueError(f"idle_s must be >= 0 seconds, got {idle_s}")
    pos = np.asarray(position, dtype=np.float64)
    if pos.shape != (3,) or not np.isfinite(pos).all() or pos[2] <= 0.5:
        raise ValueError(f"position must be (x, y, z) in metres with z > 0.5 (in front of the sensor), got {position}")
    if not 0.8 <= height <= 2.3:
        raise ValueError(f"height {height} m is not a plausible person (0.8-2.3 m)")
    start = int(round(idle_s * fps))
    end = start + int(round(reps * period_s * fps))
    needed = end + start
    if frames is None:
        frames = needed
    elif frames < end:
        raise ValueError(f"{frames} frames cannot hold {start} idle + {end - start} active frames; use more frames, fewer reps or a shorter period")
    params = SyntheticNoise() if noise is True else (noise or None)
    rng = np.random.default_rng(seed)

    t = np.arange(frames) / fps  # sample times (s)
    active = (np.arange(frames) >= start) & (np.arange(frames) < end)
    phase = np.where(active, 2 * np.pi * (t - start / fps) / period_s, 0.0)
    pose = _POSES[kind_n](phase, active, t, start / fps, end / fps)
    H = float(height)
    scale = np.ones((frames, len(_BONES)))
    if params is not None:
        scale = 1 + _ar1(rng, (frames, len(_BONES)), params.bone_sigma, params.bone_corr)
    joints = _skeleton(pose, H, scale)
    joints = joints + pos
    conf = np.full((frames, 20), 2, dtype=np.uint8)
    valid = np.ones(frames, dtype=bool)
    stamps = np.round(t * 1e6)
    if params is not None:
        sway = params.sway_m * np.stack(
            [np.sin(2 * np.pi * params.sway_hz * t + 1.3), 0.3 * np.sin(2 * np.pi * 2 * params.sway_hz * t), np.sin(2 * np.pi * 0.7 * params.sway_hz * t)],
            axis=-1,
        )
        joints = joints + sway[:, None, :]
        depth = np.clip(joints[:, :, 2], 0.5, None)
        gain = np.ones(20)
        gain[list(_EXTREMITIES)] = params.extremity_gain
        sigma = params.jitter_m * (depth / 2.5) ** 2 * gain[None, :]
        joints = joints + _ar1(rng, (frames, 20, 3), 1.0, params.jitter_corr) * sigma[:, :, None]
        inferred = np.zeros((frames, 20), dtype=bool)
        inferred[:, list(_EXTREMITIES)] = rng.random((frames, len(_EXTREMITIES))) < params.inferred_rate
        joints = joints + inferred[:, :, None] * rng.normal(0, 3 * params.jitter_m, (frames, 20, 3))
        conf[inferred] = 1
        starts = np.nonzero(rng.random(frames) < params.drop_rate)[0]
        for f, n in zip(starts, rng.integers(1, params.drop_max + 1, len(starts))):
            valid[f : f + n] = False
        limit = 0.3 * 1e6 / fps
        stamps = stamps + np.clip(rng.normal(0, params.timestamp_sigma_us, frames), -limit, limit)
    conf[~valid] = 0
    joints[~valid] = 0
    stamps = np.maximum.accumulate(np.round(stamps - stamps[0]).astype(np.int64))
    meta = {
        "synthetic": True,
        "kind": kind_n,
        "period_s": period_s,
        "period_frames": period_s * fps,
        "reps": reps,
        "active_range": [start, end],
        "idle_s": idle_s,
        "height_m": H,
        "position": [float(x) for x in position],
        "seed": int(seed),
        "noise": params is not None,
    }
    return Motion.from_joints(
        joints,
        fps,
        name=name or kind_n,
        valid=valid,
        joint_conf=conf,
        timestamps_us=stamps,
        sensor="synthetic",
        source=f"synthetic:{kind_n.replace(' ', '_')}:seed={seed}",
        meta=meta,
    )


def demo_motions(seed: int = 0) -> list[Motion]:
    """Four different exercises of 12-13 s each at 30 fps, with Kinect-like noise.

    The project's out-of-the-box demo data: arm raise (4 x 2.5 s), squat (3 x 3 s), side bend
    (4 x 2.5 s) and march in place (8 x 1.25 s), each between 1.5 s idle phases.  Every one of
    them passes through an upright pose inside its loop, so the default preset connects all
    ordered pairs (reachability 1.0); a wave keeps the arm up throughout and would be a dead end.
    """
    specs = (("arm raise", 4, 2.5), ("squat", 3, 3.0), ("side bend", 4, 2.5), ("march in place", 8, 1.25))
    return [
        synthetic_motion(kind, reps=reps, period_s=period, idle_s=1.5, fps=30, seed=seed * 1000 + i)
        for i, (kind, reps, period) in enumerate(specs)
    ]


# --------------------------------------------------------------------------------- kinematics


def _ar1(rng: np.random.Generator, shape: tuple[int, ...], sigma: float, corr: float) -> np.ndarray:
    """Stationary AR(1) noise along axis 0 with standard deviation ``sigma``."""
    e = rng.normal(0.0, sigma, shape)
    k = np.sqrt(1 - corr**2)
    # y[i] = corr * y[i-1] + k * e[i], starting at y[0] = e[0] (already stationary)
    return lfilter([k], [1.0, -corr], e, axis=0, zi=((1 - k) * e[:1]))[0]


def _ramp(t: np.ndarray, t0: float, t1: float, width: float) -> np.ndarray:
    """0 outside [t0, t1], 1 inside after a smooth rise of ``width`` seconds (and fall)."""
    up = np.clip((t - t0) / width, 0, 1)
    down = np.clip((t1 - t) / width, 0, 1)
    r = np.minimum(up, down)
    return r * r * (3 - 2 * r)


def _rest(F: int) -> dict[str, np.ndarray]:
    z = np.zeros(F)
    arm = np.full(F, np.radians(8.0))
    return {
        "lean": z, "side": z.copy(), "twist": z.copy(), "root": np.zeros((F, 3)),
        "arm_a_L": arm, "arm_f_L": z.copy(), "fore_a_L": arm.copy(), "fore_f_L": z.copy(),
        "arm_a_R": arm.copy(), "arm_f_R": z.copy(), "fore_a_R": arm.copy(), "fore_f_R": z.copy(),
        "hip_f_L": z.copy(), "shank_f_L": z.copy(), "hip_f_R": z.copy(), "shank_f_R": z.copy(),
    }


def _lift(phase: np.ndarray, active: np.ndarray) -> np.ndarray:
    """0 -> 1 -> 0 once per period, rising faster than it falls (as people do)."""
    warped = phase + _ASYMMETRY * np.sin(phase)
    return np.where(active, (1 - np.cos(warped)) / 2, 0.0)


def _pose_arm_raise(phase, active, t, t0, t1):
    p = _rest(len(phase))
    s = _lift(phase, active)
    for side in "LR":
        p[f"arm_a_{side}"] = np.radians(8 + 157 * s)
        p[f"fore_a_{side}"] = np.radians(8 + 160 * s)
    return p


def _pose_squat(phase, active, t, t0, t1):
    p = _rest(len(phase))
    s = _lift(phase, active)
    alpha, beta = np.radians(85 * s), np.radians(35 * s)  # thigh forward, shank tilt (knee ahead)
    for side in "LR":
        p[f"hip_f_{side}"] = alpha
        p[f"shank_f_{side}"] = -beta
        p[f"arm_f_{side}"] = np.radians(80 * s)
        p[f"fore_f_{side}"] = np.radians(85 * s)
    p["lean"] = np.radians(35 * s)
    p["squat"] = np.stack([alpha, beta], axis=-1)
    return p


def _pose_wave(phase, active, t, t0, t1):
    p = _rest(len(phase))
    r = _ramp(t, t0, t1, 0.4)
    swing = np.where(active, np.radians(25) * np.sin(phase), 0.0)
    p["arm_a_R"] = np.radians(8 + 82 * r)
    p["fore_a_R"] = np.radians(8) + r * (np.radians(152) + swing)
    return p


def _pose_side_bend(phase, active, t, t0, t1):
    p = _rest(len(phase))
    p["side"] = np.where(active, np.radians(28) * np.sin(phase), 0.0)
    return p


def _pose_march(phase, active, t, t0, t1):
    p = _rest(len(phase))
    s = np.where(active, np.sin(phase), 0.0)
    for side, lift in (("L", np.clip(s, 0, None)), ("R", np.clip(-s, 0, None))):
        h = np.radians(65) * lift
        p[f"hip_f_{side}"] = h
        p[f"shank_f_{side}"] = -0.1 * h
    p["arm_f_R"] = np.radians(25) * s
    p["fore_f_R"] = np.radians(25) * s + np.radians(15) * np.abs(s)
    p["arm_f_L"] = -np.radians(25) * s
    p["fore_f_L"] = -np.radians(25) * s + np.radians(15) * np.abs(s)
    return p


_POSES = {
    "arm raise": _pose_arm_raise,
    "squat": _pose_squat,
    "wave": _pose_wave,
    "side bend": _pose_side_bend,
    "march in place": _pose_march,
}


def _limb(a: np.ndarray, f: np.ndarray, sign: float) -> np.ndarray:
    """Unit vectors (F, 3) of a limb hanging down, abducted by ``a`` to side ``sign`` then flexed forward by ``f``."""
    d = np.stack([sign * np.sin(a), -np.cos(a), np.zeros_like(a)], axis=-1)
    y = d[:, 1] * np.cos(f) - d[:, 2] * np.sin(f)
    z = d[:, 1] * np.sin(f) + d[:, 2] * np.cos(f)
    return np.stack([d[:, 0], y, z], axis=-1)


def _torso_rotation(lean: np.ndarray, side: np.ndarray, twist: np.ndarray) -> np.ndarray:
    """(F, 3, 3): twist about y, then side bend about z (+ to the left), then lean forward."""
    F = len(lean)
    c, s = np.cos(-lean), np.sin(-lean)
    Rx = np.zeros((F, 3, 3))
    Rx[:, 0, 0] = 1
    Rx[:, 1, 1], Rx[:, 1, 2], Rx[:, 2, 1], Rx[:, 2, 2] = c, -s, s, c
    c, s = np.cos(side), np.sin(side)
    Rz = np.zeros((F, 3, 3))
    Rz[:, 2, 2] = 1
    Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1] = c, -s, s, c
    c, s = np.cos(twist), np.sin(twist)
    Ry = np.zeros((F, 3, 3))
    Ry[:, 1, 1] = 1
    Ry[:, 0, 0], Ry[:, 0, 2], Ry[:, 2, 0], Ry[:, 2, 2] = c, s, -s, c
    return Ry @ Rz @ Rx


def _skeleton(p: dict[str, np.ndarray], H: float, scale: np.ndarray) -> np.ndarray:
    """Joint positions (F, 20, 3) relative to the standing hip centre, camera axes."""
    F = len(p["lean"])
    L = {bone: H * scale[:, i] for i, bone in enumerate(_BONES)}
    J = np.zeros((F, 20, 3))
    up = np.array([0.0, 1.0, 0.0])
    R = _torso_rotation(p["lean"], p["side"], p["twist"])
    root = np.zeros((F, 3))
    if "squat" in p:  # keep the ankles planted: the hips drop and move back
        alpha, beta = p["squat"][:, 0], p["squat"][:, 1]
        thigh, shank = _THIGH * H, _SHANK * H
        new = np.stack([np.zeros(F), -thigh * np.cos(alpha) - shank * np.cos(beta), -thigh * np.sin(alpha) + shank * np.sin(beta)], axis=-1)
        root = np.array([0.0, -(thigh + shank), 0.0]) - new
    J[:, 0] = root

    def rot(v: np.ndarray) -> np.ndarray:
        return np.einsum("fij,fj->fi", R, np.broadcast_to(v, (F, 3)))

    J[:, 1] = J[:, 0] + rot(up) * (_SPINE_UP * L[(0, 1)])[:, None]
    J[:, 2] = J[:, 1] + rot(up) * (_CHEST_UP * L[(1, 2)])[:, None]
    J[:, 3] = J[:, 2] + rot(up) * (_HEAD_UP * L[(2, 3)])[:, None]
    for side, sign, (sh, el, wr, ha) in (("L", -1.0, (4, 5, 6, 7)), ("R", 1.0, (8, 9, 10, 11))):
        J[:, sh] = J[:, 2] + rot(np.array([sign * _SHOULDER[0], _SHOULDER[1], 0.0])) * L[(2, sh)][:, None]
        upper = np.einsum("fij,fj->fi", R, _limb(p[f"arm_a_{side}"], p[f"arm_f_{side}"], sign))
        fore = np.einsum("fij,fj->fi", R, _limb(p[f"fore_a_{side}"], p[f"fore_f_{side}"], sign))
        J[:, el] = J[:, sh] + upper * (_UPPER_ARM * L[(sh, el)])[:, None]
        J[:, wr] = J[:, el] + fore * (_FOREARM * L[(el, wr)])[:, None]
        J[:, ha] = J[:, wr] + fore * (_HAND * L[(wr, ha)])[:, None]
    for side, sign, (hp, kn, an, ft) in (("L", -1.0, (12, 13, 14, 15)), ("R", 1.0, (16, 17, 18, 19))):
        J[:, hp] = J[:, 0] + np.array([sign * _HIP[0], _HIP[1], 0.0]) * L[(0, hp)][:, None]
        h, sf = p[f"hip_f_{side}"], p[f"shank_f_{side}"]
        thigh = _limb(np.zeros(F), h, sign)
        shank = _limb(np.zeros(F), sf, sign)
        J[:, kn] = J[:, hp] + thigh * (_THIGH * L[(hp, kn)])[:, None]
        J[:, an] = J[:, kn] + shank * (_SHANK * L[(kn, an)])[:, None]
        # the foot points forward (-z) and down, turning with the shank
        down, fwd = _FOOT
        foot = np.stack([np.zeros(F), down * np.cos(sf) - fwd * np.sin(sf), down * np.sin(sf) + fwd * np.cos(sf)], axis=-1)
        J[:, ft] = J[:, an] + foot * L[(an, ft)][:, None]
    return J
