"""Sensor skeletons corrupted the way a Kinect gets them wrong, over clouds of the true body (``actor``).

``corrupt_skeletons`` renders a motion's clouds from its true skeleton, then, in runs of
consecutive frames, makes a share of its skeletons disagree with them: a jittering limb, left
and right swapped, a limb collapsed onto the torso. The true skeletons are kept in
``meta["corruption"]`` (``true_joints_from_meta``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from kinegraph.motion.synth.actor import RenderParams, render_motion
from kinegraph.motion.synth.body import AL, AR, EL, ER, FL, FR, HC, HIPL, HIPR, HL, HR, KL, KR, SL, SP, SR, WL, WR
from kinegraph.motion.camera import DepthCamera
from kinegraph.motion.types import Motion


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
