"""Cloud quality figures (DESIGN.md section 5): shape gap at junctions and fit error of shown frames.

* **Chamfer distance** of two clouds: the mean of the two directed mean nearest-neighbour
  distances, metres.  Clouds are thinned to at most ``max_points`` points at an even stride
  first (depth clouds are in raster order, so that is an even spatial sample).  Thinning raises
  every Chamfer distance a little (sparser samples lie farther apart), so a gap is only ever
  compared with a reference thinned the same way.
* **Shape gap** of a junction: the largest Chamfer distance between consecutive shown clouds
  across it (from the last unspliced frame before it to the first unspliced frame after it),
  divided by the median Chamfer distance between consecutive captured frames of the motions
  (1.0 = the junction looks like an ordinary step of the capture).  Measured twice: with the
  spliced frames showing the captured clouds they replace (before deformation) and with their
  deformed clouds (after).
* **Fit error** of shown frames (section 4.6) before and after repair, summarised.
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from scipy.spatial import cKDTree

from kinegraph.motion.clouds.streamed import release
from kinegraph.motion.types import Motion

__all__ = [
    "chamfer",
    "chamfer_reference",
    "junction_clouds",
    "shape_gap",
    "fit_summary",
    "summarize",
    "shown_frames",
    "cloud_quality",
]


def _thin(points: np.ndarray, max_points: int) -> np.ndarray:
    p = np.asarray(points)
    if max_points and len(p) > max_points:
        p = p[:: -(-len(p) // max_points)]
    return p


def chamfer(a: np.ndarray, b: np.ndarray, *, max_points: int = 2000) -> float:
    """Symmetric Chamfer distance (m): mean of the two directed mean nearest-neighbour distances.

    Parameters
    ----------
    a, b : ndarray of shape (Pa, 3) and (Pb, 3)
    max_points : int
        Each cloud is thinned to at most this many points (even stride); 0 = all.

    Returns
    -------
    float
        NaN when either cloud is empty.
    """
    a = _thin(a, max_points)
    b = _thin(b, max_points)
    for name, x in (("a", a), ("b", b)):
        if x.ndim != 2 or x.shape[1] != 3:
            raise ValueError(f"cloud {name} must have shape (P, 3), got {x.shape}")
    if len(a) == 0 or len(b) == 0:
        return float("nan")
    da = cKDTree(b).query(a, k=1)[0].mean()
    db = cKDTree(a).query(b, k=1)[0].mean()
    return float(0.5 * (da + db))


def chamfer_reference(
    motions: Sequence[Motion], *, pairs_per_motion: int = 24, max_points: int = 2000, seed: int = 0
) -> float:
    """Median Chamfer distance between consecutive captured frames (the shape-gap unit).

    Parameters
    ----------
    motions : sequence of Motion
        Motions without clouds are skipped.
    pairs_per_motion : int
        At most this many consecutive pairs (f, f + 1) per motion, both valid and non-empty,
        chosen at random without replacement.
    max_points : int
        Thinning of each cloud, as in ``chamfer``.
    seed : int
        Seed of the pair choice.

    Returns
    -------
    float
        Metres; NaN when no motion has two consecutive frames with clouds.
    """
    rng = np.random.default_rng(seed)
    vals = []
    for m in motions:
        if not m.has_cloud or m.n_frames < 2:
            continue
        cnt = np.diff(m.point_offsets)
        ok = m.valid[:-1] & m.valid[1:] & (cnt[:-1] > 0) & (cnt[1:] > 0)
        cand = np.flatnonzero(ok)
        if len(cand) > pairs_per_motion:
            cand = np.sort(rng.choice(cand, size=pairs_per_motion, replace=False))
        vals += [chamfer(m.cloud(f), m.cloud(f + 1), max_points=max_points) for f in cand]
        release(m)  # a mapped cloud's pages go back (session-20: ~870 MB over the twenty motions otherwise)
    return float(np.median(vals)) if vals else float("nan")


def junction_clouds(motions: Sequence[Motion], splice, deformed: Sequence[np.ndarray] | None = None) -> list[np.ndarray]:
    """The clouds shown across a junction, in the source motion's coordinates.

    Parameters
    ----------
    motions : sequence of Motion
        Motions with clouds, indexed by the splice's motion indices.
    splice : Splice
        Its ``replaced`` (2n, 2) frames, ``n``, ``source``/``target``, ``from_frame``/``to_frame``
        and ``alignment`` (target-to-source floor transform or None) are read.
    deformed : sequence of 2n ndarrays of shape (Pk, 3), optional
        Clouds shown in place of the replaced frames; None = the captured clouds (no deformation).

    Returns
    -------
    list of 2n + 2 ndarrays of shape (Pk, 3)
        A[p - n], the 2n spliced frames, B[q + n + 1]; target-side clouds mapped into the source's
        coordinates through the splice's alignment.
    """
    n = int(splice.n)
    A, B = motions[splice.source], motions[splice.target]
    before = int(splice.from_frame) - n
    after = int(splice.to_frame) + n
    if before < 0 or after >= B.n_frames:
        raise ValueError(f"junction {splice.from_frame}->{splice.to_frame} needs frames {before} and {after}, outside the motions")
    shown = [A.cloud(before)]
    for k, (mi, f) in enumerate(np.asarray(splice.replaced)):
        shown.append(motions[mi].cloud(f) if deformed is None else np.asarray(deformed[k]))
    shown.append(B.cloud(after))
    align = getattr(splice, "alignment", None)
    if align is not None:
        for k in range(n + 1, 2 * n + 2):  # target side: B coordinates -> A coordinates
            shown[k] = align.apply(shown[k])
    return shown


def shape_gap(clouds: Sequence[np.ndarray], reference: float, *, max_points: int = 2000) -> float:
    """Largest Chamfer distance between consecutive clouds, relative to ``reference``.

    Parameters
    ----------
    clouds : sequence of ndarray of shape (Pk, 3)
        Consecutive shown clouds (e.g. ``junction_clouds``).
    reference : float
        Median Chamfer distance between consecutive captured frames (``chamfer_reference``).
    max_points : int
        Thinning, the same as used for the reference.

    Returns
    -------
    float
        1.0 = the junction looks like an ordinary step of the capture; NaN when undefined.
    """
    if not (np.isfinite(reference) and reference > 0):
        return float("nan")
    gaps = [chamfer(a, b, max_points=max_points) for a, b in zip(clouds[:-1], clouds[1:])]
    gaps = [g for g in gaps if np.isfinite(g)]
    return float(max(gaps) / reference) if gaps else float("nan")


def _tree_chamfer(a: np.ndarray, ta, b: np.ndarray, tb) -> float:
    """``chamfer`` of thinned clouds a, b with their k-d trees built already (the same figure)."""
    if len(a) == 0 or len(b) == 0:
        return float("nan")
    da = tb.query(a, k=1)[0].mean()
    db = ta.query(b, k=1)[0].mean()
    return float(0.5 * (da + db))


def _junction_gaps(before: Sequence[np.ndarray], after: Sequence[np.ndarray] | None, reference: float,
                   max_points: int) -> tuple[float, float]:
    """``shape_gap`` of a junction's captured clouds and of its deformed ones, each cloud's k-d
    tree built once (the two lists share their first and last clouds, ``junction_clouds``)."""
    def trees(clouds, reuse=None):
        thin = [_thin(np.asarray(c), max_points) for c in clouds]
        out = []
        for i, t in enumerate(thin):
            if t.ndim != 2 or t.shape[1] != 3:
                raise ValueError(f"cloud {i} must have shape (P, 3), got {t.shape}")
            if reuse is not None and reuse[i] is not None:
                out.append(reuse[i])
            else:
                out.append(cKDTree(t) if len(t) else None)
        return thin, out

    def gap(thin, tr):
        if not (np.isfinite(reference) and reference > 0):
            return float("nan")
        gaps = [_tree_chamfer(thin[i], tr[i], thin[i + 1], tr[i + 1]) for i in range(len(thin) - 1)]
        gaps = [g for g in gaps if np.isfinite(g)]
        return float(max(gaps) / reference) if gaps else float("nan")

    t0, tr0 = trees(before)
    g0 = gap(t0, tr0)
    if after is None:
        return g0, float("nan")
    shared = [tr0[0]] + [None] * (len(after) - 2) + [tr0[-1]]
    t1, tr1 = trees(after, shared)
    return g0, gap(t1, tr1)


def fit_summary(fit: np.ndarray, threshold: float = 0.1) -> dict[str, float]:
    """Mean, median, 95th percentile and share above ``threshold`` of fit errors (NaN ignored)."""
    f = np.asarray(fit, dtype=np.float64)
    f = f[np.isfinite(f)]
    if f.size == 0:
        return {"frames": 0, "mean": float("nan"), "median": float("nan"), "p95": float("nan"), "above_share": float("nan")}
    return {
        "frames": int(f.size),
        "mean": float(f.mean()),
        "median": float(np.median(f)),
        "p95": float(np.percentile(f, 95)),
        "above_share": float((f > threshold).mean()),
    }


def summarize(values: Sequence[float]) -> dict[str, float]:
    """Median, mean and max of finite values (count included)."""
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=np.float64)
    if v.size == 0:
        return {"count": 0, "median": float("nan"), "mean": float("nan"), "max": float("nan")}
    return {"count": int(v.size), "median": float(np.median(v)), "mean": float(v.mean()), "max": float(v.max())}


def shown_frames(motion: Motion, span: tuple[int, int] | None) -> np.ndarray:
    """(F,) bool: the valid frames a player shows, ``span`` = (lo, hi) inclusive (the playback
    model's range, ``playback.PlaybackModel.lo/hi``; every valid frame when None)."""
    mask = np.zeros(motion.n_frames, dtype=bool)
    if span is None:
        mask[:] = motion.valid
    else:
        mask[int(span[0]) : int(span[1]) + 1] = True
        mask &= motion.valid
    return mask


def cloud_quality(
    repaired: Sequence[Motion],
    report,
    splices: Sequence,
    clouds: Sequence,
    spans: Sequence,
    *,
    distance: str = "joint",
    max_points: int = 1500,
) -> tuple[dict, list[dict | None]]:
    """Cloud figures of a built graph: fit error of shown frames, shape gap and fit at junctions.

    Parameters
    ----------
    repaired : sequence of Motion
        Motions after repair (their clouds are the captured ones).
    report : RepairReport or None
        From ``fitting.repair_motions`` (fit errors before/after repair per frame).
    splices : sequence of Splice
        All junctions, in the order of ``clouds``.
    clouds : sequence of SplicedClouds or None
        The deformed clouds of each splice (``deform_splices.deform_splices``).
    spans : sequence of (int, int) or None
        One per motion: the frames lo..hi a player shows (``playback.PlaybackModel`` ranges).
    distance : {"joint", "bone"}
        Point-to-skeleton distance for the fit of spliced frames (as used by repair).
    max_points : int
        Cloud thinning for Chamfer distances and fits.

    Returns
    -------
    summary : dict
        ``fit_shown_before`` / ``fit_shown_after`` (``fit_summary``), ``chamfer_reference_m``,
        ``shape_gap_before`` / ``shape_gap_after`` (``summarize`` over junctions),
        ``fit_spliced_before`` / ``fit_spliced_after`` (captured vs deformed cloud against the
        spliced skeleton), ``deform`` (handle residual and edge distortion summaries).
    per_splice : list of dict or None
        Per junction: ``shape_gap_before``, ``shape_gap_after``, ``fit_spliced_before``,
        ``fit_spliced_after``, ``handle_residual_mean``, ``edge_distortion_mean``; None without clouds.
    """
    from kinegraph.motion.clouds.fit_error import bones_for, fit_error_to_skeletons

    summary: dict = {}
    if report is not None:
        fb, fa, above_b, above_a = [], [], [], []
        for i, m in enumerate(repaired):
            r = report.motions[i] if i < len(report.motions) else None
            if r is None:
                continue
            shown = shown_frames(m, spans[i] if i < len(spans) else None)
            fb.append(r.fit_before[shown]); fa.append(r.fit_after[shown])
            above_b.append(r.fit_before[shown] > r.threshold); above_a.append(r.fit_after[shown] > r.threshold)
        if fb:
            b, a = np.concatenate(fb), np.concatenate(fa)
            summary["fit_shown_before"] = {**fit_summary(b, np.inf), "above_share": float(np.mean(np.concatenate(above_b))) if b.size else float("nan")}
            summary["fit_shown_after"] = {**fit_summary(a, np.inf), "above_share": float(np.mean(np.concatenate(above_a))) if a.size else float("nan")}
    ref = chamfer_reference([m for m in repaired if m.has_cloud], max_points=max_points)
    summary["chamfer_reference_m"] = ref
    motions = repaired

    def junction(sc) -> dict | None:
        s, c = sc
        if s is None or len(s.replaced) == 0 or not all(motions[int(mi)].has_cloud for mi in np.asarray(s.replaced)[:, 0]):
            return None
        # without deformed clouds (deformation off) only the "before" figures exist
        g0, g1 = _junction_gaps(junction_clouds(motions, s), junction_clouds(motions, s, c.clouds) if c is not None else None,
                                ref, max_points)
        f0, f1 = [], []
        for k, (mi, f) in enumerate(np.asarray(s.replaced)):
            m = motions[int(mi)]
            bones = bones_for(m) if distance == "bone" else None
            sk = np.asarray(s.joints[k])[None]
            f0.append(fit_error_to_skeletons(_thin(m.cloud(int(f)), max_points), sk, distance=distance, bones=bones)[0])
            if c is not None:
                f1.append(fit_error_to_skeletons(_thin(c.cloud(k), max_points), sk, distance=distance, bones=bones)[0])
        reps = [r for r in c.reports if r is not None] if c is not None else []
        return {
            "shape_gap_before": g0,
            "shape_gap_after": g1,
            "fit_spliced_before": float(np.nanmean(f0)) if f0 else float("nan"),
            "fit_spliced_after": float(np.nanmean(f1)) if f1 else float("nan"),
            "handle_residual_mean": float(np.mean([r.handle_residual_mean for r in reps])) if reps else float("nan"),
            "edge_distortion_mean": float(np.mean([r.edge_distortion_mean for r in reps])) if reps else float("nan"),
        }

    # junctions two at a time: the k-d trees (scipy) and the fit kernels (numba) run without the
    # GIL; results in junction order, the same figures as one at a time
    pairs = list(zip(splices, clouds))
    per: list[dict | None] = []
    touched: set[int] = set()

    def collect(results) -> None:
        # mapped clouds (streamed.py): the pages read go back every 32 junctions, not at the end
        for (s, _), item in zip(pairs, results):
            per.append(item)
            if s is not None:
                touched.update([int(s.source), int(s.target), *np.asarray(s.replaced).reshape(-1, 2)[:, 0].tolist()])
            if len(per) % 32 == 0:
                for mi in touched:
                    release(motions[mi])
                touched.clear()

    if len(pairs) >= 8:
        with ThreadPoolExecutor(max_workers=2) as pool:
            collect(pool.map(junction, pairs))
    else:
        collect(junction(p) for p in pairs)
    done = [item for item in per if item is not None]
    gb = [i["shape_gap_before"] for i in done]
    ga = [i["shape_gap_after"] for i in done]
    fsb = [i["fit_spliced_before"] for i in done]
    fsa = [i["fit_spliced_after"] for i in done]
    res = [i["handle_residual_mean"] for i in done]
    dis = [i["edge_distortion_mean"] for i in done]
    summary["shape_gap_before"] = summarize(gb)
    summary["shape_gap_after"] = summarize(ga)
    summary["fit_spliced_before"] = summarize(fsb)
    summary["fit_spliced_after"] = summarize(fsa)
    summary["deform"] = {"handle_residual_m": summarize(res), "edge_distortion": summarize(dis)}
    return summary, per
