"""Exemplar repair of skeletons that do not fit their clouds (DESIGN.md section 4.6, the paper's 4.4).

Frames whose fit error (``fit_error``) exceeds the threshold (0.1 m) are suspect; each suspect
skeleton is replaced by the exemplar, among all skeletons of all motions, that fits the frame's
cloud best; frames still above the threshold are excluded from loop and transition candidates.

Exemplar search is coarse-to-fine: ``coarse_points`` random points rank every exemplar (exactly,
but pruned by pose clusters: ``exemplar_index``), then the best ``fine_candidates`` are scored
like the fit error itself.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from kinegraph.motion.clouds.exemplar_index import ExemplarIndex
from kinegraph.motion.clouds.fit_error import bones_for, fit_error_pairs, fit_errors, joint_mask
from kinegraph.motion.clouds.streamed import release
from kinegraph.motion.joints import KINECT_V1_BONES
from kinegraph.motion.params import RepairParams
from kinegraph.motion.types import Motion

__all__ = [
    "RepairParams",
    "MotionRepair",
    "RepairReport",
    "repair_motions",
]


@dataclass(frozen=True, eq=False)
class MotionRepair:
    """What repair did to one motion.

    Attributes
    ----------
    fit_before, fit_after : ndarray of shape (F,), float64
        Fit error (m) of each frame with its captured / repaired skeleton; NaN where the frame
        has no skeleton or no cloud points.
    replaced : ndarray of shape (F,), bool
        The skeleton was replaced by an exemplar.
    excluded : ndarray of shape (F,), bool
        Still above the threshold after repair: not a loop/transition candidate.
    exemplar : ndarray of shape (F, 2), int64
        (motion index, frame) of the exemplar used, -1 where not replaced.
    threshold : float or ndarray of shape (F,)
        Fit error (m) above which this motion's frames were suspect / excluded (per frame with a
        running-median relative threshold).
    interpolated : ndarray of shape (F,), bool, optional
        Replaced by the interpolation of good neighbours (``temporal_gap``) instead of an exemplar.
    """

    name: str
    fit_before: np.ndarray
    fit_after: np.ndarray
    replaced: np.ndarray
    excluded: np.ndarray
    exemplar: np.ndarray
    threshold: float | np.ndarray
    interpolated: np.ndarray | None = None

    @property
    def suspect(self) -> np.ndarray:
        """(F,) bool: frames above the threshold before repair."""
        return np.nan_to_num(self.fit_before, nan=0.0) > self.threshold

    def shares(self) -> dict[str, float]:
        """Shares of measured frames: suspect, replaced, excluded, and mean fit before/after."""
        measured = np.isfinite(self.fit_before)
        n = max(int(measured.sum()), 1)
        return {
            "frames": int(measured.sum()),
            "threshold": float(np.nanmedian(self.threshold)) if np.ndim(self.threshold) else float(self.threshold),
            "suspect_share": float(self.suspect[measured].sum() / n),
            "replaced_share": float(self.replaced[measured].sum() / n),
            "excluded_share": float(self.excluded[measured].sum() / n),
            "fit_before_mean": float(np.nanmean(self.fit_before)) if measured.any() else float("nan"),
            "fit_after_mean": float(np.nanmean(self.fit_after)) if measured.any() else float("nan"),
        }


@dataclass(frozen=True, eq=False)
class RepairReport:
    """Per-motion repair results (list aligned with the input motions; None = no cloud)."""

    params: RepairParams
    motions: list[MotionRepair | None] = field(default_factory=list)

    def suspect(self, i: int) -> np.ndarray:
        """(F,) bool: frames of motion ``i`` above the threshold before repair."""
        r = self.motions[i]
        if r is None:
            raise ValueError(f"motion {i} has no cloud, so it has no fit errors")
        return r.suspect

    def excluded_mask(self, i: int, n_frames: int) -> np.ndarray:
        """(F,) bool exclusion mask of motion ``i`` (all False for motions without a cloud)."""
        r = self.motions[i]
        return np.zeros(n_frames, dtype=bool) if r is None else r.excluded.copy()

    def summary(self) -> dict[str, float]:
        """Shares over all frames of all motions with clouds."""
        done = [r for r in self.motions if r is not None]
        if not done:
            return {"frames": 0}
        fb = np.concatenate([r.fit_before for r in done])
        fa = np.concatenate([r.fit_after for r in done])
        sus = np.concatenate([r.suspect for r in done])
        rep = np.concatenate([r.replaced for r in done])
        exc = np.concatenate([r.excluded for r in done])
        measured = np.isfinite(fb)
        n = max(int(measured.sum()), 1)
        return {
            "frames": int(measured.sum()),
            "suspect_share": float(sus[measured].sum() / n),
            "replaced_share": float(rep[measured].sum() / n),
            "excluded_share": float(exc[measured].sum() / n),
            "fit_before_mean": float(np.nanmean(fb)) if measured.any() else float("nan"),
            "fit_after_mean": float(np.nanmean(fa)) if measured.any() else float("nan"),
        }

    def to_json(self) -> dict:
        """JSON-ready summary (per motion shares; no per-frame arrays)."""
        out = {"summary": self.summary(), "motions": []}
        for r in self.motions:
            out["motions"].append(None if r is None else {"name": r.name, **r.shares()})
        return out


def _threshold(fit: np.ndarray, params: RepairParams) -> float | np.ndarray:
    """The suspect/exclusion threshold of a motion: metres, or (F,) metres per frame."""
    if params.threshold_mode == "absolute":
        return float(params.threshold)
    ok = np.isfinite(fit)
    if not ok.any():
        return np.inf
    med = float(np.median(fit[ok]))
    if params.relative_window <= 1:
        return params.relative_factor * med
    from scipy.ndimage import median_filter

    filled = np.where(ok, fit, med)
    return params.relative_factor * median_filter(filled, size=int(params.relative_window), mode="nearest")


def _coarse_subsets(motion: Motion, frames: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """(Q, n, 3) float32 random points of each frame's cloud (with replacement if it is small)."""
    out = np.empty((len(frames), n, 3), dtype=np.float32)
    off = motion.point_offsets
    for q, f in enumerate(frames):
        a, b = int(off[f]), int(off[f + 1])
        cnt = b - a
        idx = rng.choice(cnt, size=n, replace=cnt < n) if cnt > 0 else np.zeros(n, np.int64)
        out[q] = motion.points[a + idx]
    return out


def _temporal_candidates(m: Motion, suspect: np.ndarray, fit: np.ndarray, thr, params: RepairParams):
    """Linear interpolation of the nearest good frames around each suspect frame.

    Returns fit errors (Q,), skeletons (Q, J, 3), joint masks (Q, J) and whether a candidate
    exists (Q,): both neighbours good (valid, fit at or below the threshold) and at most
    ``temporal_gap`` frames of non-good frames between them.
    """
    F = m.n_frames
    good = m.valid & np.isfinite(fit) & (np.nan_to_num(fit, nan=np.inf) <= thr)
    idx = np.arange(F)
    prev = np.where(good, idx, -1)
    prev = np.maximum.accumulate(prev)
    nxt = np.where(good, idx, F)
    nxt = np.minimum.accumulate(nxt[::-1])[::-1]
    a = prev[suspect]
    b = nxt[suspect]
    ok = (a >= 0) & (b < F) & (b - a - 1 <= params.temporal_gap)
    a = np.where(ok, a, suspect)
    b = np.where(ok, b, suspect)
    w = np.where(ok, (suspect - a) / np.maximum(b - a, 1), 0.0)[:, None, None].astype(np.float32)
    sk = (1 - w) * m.joints[a] + w * m.joints[b]
    mask = joint_mask(m)[a] & joint_mask(m)[b]
    err = fit_error_pairs(m, suspect, sk, mask, distance=params.distance, max_points=params.fit_points)
    return np.where(ok, np.nan_to_num(err, nan=np.inf), np.inf), sk.astype(np.float32), mask, ok


def _bounded(n: int, limit: int) -> np.ndarray:
    """Indices of at most ``limit`` of ``n`` items, evenly spread (all when ``limit`` is 0 or more than ``n``)."""
    if limit <= 0 or n <= limit:
        return np.arange(n)
    return np.unique(np.floor(np.arange(limit) * (n / limit)).astype(np.int64))


def repair_motions(motions: list[Motion], params: RepairParams = RepairParams()) -> tuple[list[Motion], RepairReport]:
    """Repair skeletons that do not fit their clouds, by exemplar search over all motions.

    1. Suspect frames: fit error above ``params.threshold`` (or, with
       ``threshold_mode="relative"``, above ``relative_factor`` times the motion's median).
    2. Each suspect skeleton is replaced by the skeleton, among all valid frames of all motions,
       with the least fit error against the frame's cloud (coarse-to-fine search), when that is
       lower than the frame's own.
    3. Frames still above the threshold are marked excluded (use them in no loop/transition).

    Motions without a cloud pass unchanged (their report entry is None); their skeletons still
    serve as exemplars.  Inputs are not modified.

    Parameters
    ----------
    motions : list of Motion
        All with the same joint count (convert with ``to_kinect_v1()`` first).
    params : RepairParams

    Returns
    -------
    repaired : list of Motion
        New motions (joints and joint_conf replaced where repaired; other arrays shared).
    report : RepairReport
    """
    if not isinstance(params, RepairParams):
        raise TypeError(f"params must be a RepairParams, got {type(params).__name__}")
    motions = list(motions)
    if not motions:
        return [], RepairReport(params, [])
    J = motions[0].n_joints
    for m in motions:
        if not isinstance(m, Motion):
            raise TypeError(f"repair_motions takes Motion objects, got {type(m).__name__}")
        if m.n_joints != J:
            raise ValueError(
                f"motions have different joint counts ({J} and {m.n_joints} in {m.name!r}); "
                "convert them all with motion.to_kinect_v1() first"
            )
    if params.root_joint >= J:
        raise ValueError(f"RepairParams.root_joint={params.root_joint} but skeletons have {J} joints")

    # exemplar pool: every valid skeleton of every motion, or, above params.pool_max skeletons,
    # an even stride through them (neighbouring frames at 30 fps are near twins)
    pool_src = [(mi, f) for mi, m in enumerate(motions) for f in np.flatnonzero(m.valid)]
    pool_idx = np.array(pool_src, dtype=np.int64).reshape(-1, 2)
    keep = _bounded(len(pool_idx), params.pool_max)
    pool_idx = pool_idx[keep]
    pool_sk = (np.concatenate([m.joints[m.valid] for m in motions])[keep].astype(np.float32) if len(pool_idx)
               else np.zeros((0, J, 3), np.float32))
    pool_mask = np.concatenate([joint_mask(m)[m.valid] for m in motions])[keep] if len(pool_idx) else np.zeros((0, J), bool)
    root = params.exemplar_align == "root"
    pool_root = pool_sk[:, params.root_joint, :] if root else np.zeros((len(pool_sk), 3), np.float32)
    use_bones = params.distance == "bone"
    bones = np.asarray(KINECT_V1_BONES, dtype=np.int64) if use_bones else np.zeros((0, 2), np.int64)
    if use_bones:
        for m in motions:
            bones_for(m)
    rng = np.random.default_rng(params.seed)
    index = None  # the exemplar clusters, made when the first motion has suspects

    out_motions: list[Motion] = []
    reports: list[MotionRepair | None] = []
    for mi, m in enumerate(motions):
        if not m.has_cloud:
            out_motions.append(m)
            reports.append(None)
            continue
        F = m.n_frames
        before = fit_errors(m, distance=params.distance, max_points=params.fit_points)
        after = before.copy()
        replaced = np.zeros(F, dtype=bool)
        exemplar = np.full((F, 2), -1, dtype=np.int64)
        interpolated = np.zeros(F, dtype=bool)
        joints, conf = m.joints, m.joint_conf
        thr = _threshold(before, params)
        if params.enabled:
            suspect = np.flatnonzero(np.nan_to_num(before, nan=0.0) > thr)
            if len(suspect) and len(pool_sk):
                subs = _coarse_subsets(m, suspect, params.coarse_points, rng)
                sub_root = m.joints[suspect, params.root_joint, :] if root else np.zeros((len(suspect), 3), np.float32)
                # the k best exemplars by the coarse error, as a full grid's argpartition would pick
                # them, without scoring the exemplars a near pose already shows to be worse
                k = min(params.fine_candidates, len(pool_sk))
                if index is None:
                    index = ExemplarIndex(pool_sk, pool_mask, np.ascontiguousarray(pool_root, np.float32))
                best, _ = index.topk(subs, np.ascontiguousarray(sub_root, np.float32), bones, use_bones, k)
                found = best >= 0
                best = np.where(found, best, 0)
                frames = np.repeat(suspect, k)
                cand = best.reshape(-1)
                shifts = (m.joints[frames, params.root_joint, :] - pool_root[cand]) if root else None
                fine = fit_error_pairs(m, frames, pool_sk[cand], pool_mask[cand], distance=params.distance,
                                       max_points=params.fit_points, shifts=shifts).reshape(len(suspect), k)
                fine = np.where(found, np.nan_to_num(fine, nan=np.inf), np.inf)
                pick = np.argmin(fine, axis=1)
                best_err = fine[np.arange(len(suspect)), pick]
                best_pool = best[np.arange(len(suspect)), pick]
                interp = np.zeros(len(suspect), dtype=bool)
                if params.temporal_gap > 0:
                    t_err, t_sk, t_mask, t_ok = _temporal_candidates(m, suspect, before, thr, params)
                    interp = t_ok & (t_err <= (1.0 + params.temporal_tolerance) * best_err)
                    best_err = np.where(interp, t_err, best_err)
                better = best_err < (1.0 - params.min_improvement) * before[suspect]
                if better.any():
                    joints = m.joints.copy()
                    conf = m.joint_conf.copy()
                    fr = suspect[better]
                    pi = best_pool[better]
                    new = pool_sk[pi]
                    if root:
                        new = new + (m.joints[fr, params.root_joint, :] - pool_root[pi])[:, None, :]
                    joints[fr] = new
                    conf[fr] = np.stack([motions[pool_idx[p, 0]].joint_conf[pool_idx[p, 1]] for p in pi])
                    exemplar[fr] = pool_idx[pi]
                    ti = interp[better]
                    if ti.any():  # interpolated frames: the good neighbours' blend, no exemplar
                        sel = np.flatnonzero(better)[ti]
                        joints[fr[ti]] = t_sk[sel]
                        conf[fr[ti]] = np.where(t_mask[sel], 1, 0).astype(np.uint8)  # "inferred"
                        exemplar[fr[ti]] = -1
                        interpolated[fr[ti]] = True
                    after[fr] = best_err[better]
                    replaced[fr] = True
            excluded = np.nan_to_num(after, nan=0.0) > thr
        else:
            excluded = np.zeros(F, dtype=bool)
        if replaced.any():
            meta = {**m.meta, "repaired_frames": int(replaced.sum())}
            out_motions.append(m.replace(joints=joints, joint_conf=conf, meta=meta))
        else:
            out_motions.append(m)
        reports.append(MotionRepair(m.name, before, after, replaced, excluded, exemplar, thr, interpolated))
        release(m)  # a mapped cloud's pages go back: the next motion's are read from its file
    return out_motions, RepairReport(params, reports)
