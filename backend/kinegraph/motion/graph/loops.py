"""Self-loops inside one motion (Eq. 3 and what the product adds to it).

A self-loop is a frame pair (p, q), p < q, whose DistMotion is small: after frame q the player
continues at p + 1, so graph.json holds ``loop = {start: p + 1, end: q, cost}``.

The paper picks the pair minimising W(p, q) * DistMotion(p, q) with W = |(p - q) / F|^2 over all
p < q longer than a minimum. Taken literally this hugs the minimum length and happily loops a
rest phase. With the default parameters a candidate must also

- be a local minimum of DistMotion over (p, q) (within +-N frames),
- be at least ``min_period_fraction`` of the movement's period long (period estimated from the
  motion, see ``activity.movement_period``),
- hold the activity: its mean joint movement per frame at least ``activity_fraction`` of the
  motion's active part, with both ends inside the active part.

A loop also holds at most ``max_untracked_share`` untracked frames (the player shows them) and, in
every preset, leaves room for its own splice.

Motions that travel (walks): when the body's mean speed over the floor during the active part
(``travel_velocity``) reaches ``loops.travel_min_speed``, the windows are compared after the floor
transform of Kovar, Gleicher and Pighin (rotation about the up axis, translation on the floor;
``align.aligned_dist_motion_band``), under the same rules, and the loop carries that transform
(``Loop.alignment``). Every other motion is compared in place exactly as before.

DistMotion along lags comes from ``distance.dist_motion_band`` (linear in F), in row chunks so
that even an hour-long motion keeps a bounded band in memory.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import minimum_filter

from kinegraph.motion.graph.activity import Activity, analyse_activity
from kinegraph.motion.graph.align import Alignment, aligned_dist_motion, aligned_dist_motion_band, alignment_from_pair
from kinegraph.motion.graph.distance import dist_motion_band
from kinegraph.motion.params import GraphParams
from kinegraph.motion.graph.quality import accel_reference, seam_jerk
from kinegraph.motion.graph.splice import make_splice

__all__ = ["Loop", "LoopSearch", "find_loop", "splice_ready", "travel_velocity"]

#: Largest band (rows x lags) held at once, entries (float32: 4 bytes each).
_BAND_BUDGET = 24_000_000
#: Candidates (cheapest by score) whose junction the seam check (``loops.max_seam_jerk``) tries.
_SEAM_CANDIDATES = 8
#: Fewest rows per chunk of the band.
_MIN_CHUNK = 1024


@dataclass(frozen=True)
class Loop:
    """A self-loop: after frame ``q`` the player continues at frame ``p + 1``.

    Attributes
    ----------
    p, q : int
        The matched pair, p < q.
    cost : float
        DistMotion(p, q), metres summed over joints (after the floor transform when
        ``alignment`` is set).
    alignment : Alignment or None
        For a motion that travels: the floor transform that maps the frames shown after the
        junction (the loop start side, frames p + 1 ...) into the coordinates of the frames shown
        before it (... q), ``x' = R(angle) x + t``, as for a transition's target. A player that
        keeps a placement matrix W sets ``W <- W @ alignment.matrix`` at each pass through the loop
        junction, so a walk keeps walking forward. None: the loop plays in place.
    """

    p: int
    q: int
    cost: float
    alignment: Alignment | None = None

    @property
    def start(self) -> int:
        """First frame of the loop (graph.json ``loop.start``)."""
        return self.p + 1

    @property
    def end(self) -> int:
        """Last frame of the loop (graph.json ``loop.end``)."""
        return self.q

    @property
    def length(self) -> int:
        """Frames in one pass of the loop."""
        return self.q - self.p

    @classmethod
    def from_frames(cls, start: int, end: int, cost: float, alignment: Alignment | None = None) -> "Loop":
        """The loop of graph.json's ``start``/``end`` (the one place the ±1 to (p, q) is made)."""
        return cls(int(start) - 1, int(end), float(cost), alignment)


@dataclass(frozen=True)
class LoopSearch:
    """What the loop search found and why.

    Attributes
    ----------
    loop : Loop or None
        The chosen loop; None when no candidate was acceptable.
    activity : Activity
        Speed, active part and period of the motion.
    min_lag, max_lag : int
        Loop lengths searched, frames.
    candidates : int
        Pairs that passed every rule.
    reason : str
        Why there is no loop (empty when there is one).
    travel_speed : float
        Mean speed of the body over the floor during the active part, m/s (``travel_velocity``).
    aligned : bool
        True when the motion counts as traveling (``travel_speed >= loops.travel_min_speed``) and
        the windows were compared after floor alignment.
    """

    loop: Loop | None
    activity: Activity
    min_lag: int
    max_lag: int
    candidates: int
    reason: str = ""
    travel_speed: float = 0.0
    aligned: bool = False


def splice_ready(valid: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Which frames can end or start a junction of an n-frame splice.

    Returns
    -------
    ok_from : ndarray of shape (F,), bool
        Frame p can be shown last before a junction: A[p-2n .. p] exist and are valid.
    ok_to : ndarray of shape (F,), bool
        Frame s can be shown first after a junction: B[s .. s+2n] exist and are valid.
    """
    v = np.asarray(valid, dtype=bool)
    F = len(v)
    bad = np.concatenate(([0], np.cumsum(~v)))
    f = np.arange(F)
    lo = f - 2 * n
    ok_from = (lo >= 0) & (bad[f + 1] - bad[np.clip(lo, 0, F)] == 0)
    hi = f + 2 * n
    ok_to = (hi < F) & (bad[np.clip(hi + 1, 0, F)] - bad[f] == 0)
    return ok_from, ok_to


#: Kinect v1 HipCenter, HipLeft, HipRight: the body's floor position when present
_HIPS = (0, 12, 16)


def travel_velocity(
    joints: np.ndarray,
    valid: np.ndarray,
    span: tuple[int, int],
    fps: float,
    *,
    joint_mask: np.ndarray | None = None,
    up_axis: int = 1,
) -> np.ndarray:
    """Mean velocity of the body over the floor during ``span``, metres per second.

    The body's floor position is the mean of the hip joints (Kinect v1 HipCenter, HipLeft,
    HipRight, those present), or the centroid of the joints used when the skeleton has none; the
    velocity is the least-squares slope of that position against time over the tracked frames
    of ``span``. Joint jitter averages out of a slope, and a movement that goes and comes back (a
    lunge, a sway, a step aside and back) has none, so an in-place exercise stays near 0; a walk
    that crosses the floor has its walking speed.

    Parameters
    ----------
    joints : ndarray of shape (F, J, 3)
    valid : ndarray of shape (F,), bool
    span : (first, last) frames, inclusive (the active part)
    fps : float
    joint_mask : ndarray of shape (J,), bool, optional
    up_axis : int
        Vertical axis (Kinect camera space: 1).

    Returns
    -------
    ndarray of shape (2,)
        Velocity along the two floor axes (``align`` order: z then x for y up); zeros when
        fewer than two tracked frames lie in ``span``.
    """
    X = np.asarray(joints)
    F, J = X.shape[:2]
    mask = np.ones(J, dtype=bool) if joint_mask is None else np.asarray(joint_mask, dtype=bool)
    a, b = max(0, int(span[0])), min(F - 1, int(span[1]))
    ok = np.asarray(valid, dtype=bool)[a : b + 1]
    if np.count_nonzero(ok) < 2 or not mask.any():
        return np.zeros(2)
    hips = [j for j in _HIPS if J == 20 and mask[j]]
    use = np.asarray(hips) if hips else np.flatnonzero(mask)
    ia, ib = [(1, 2), (2, 0), (0, 1)][up_axis]
    seg = X[a : b + 1]
    pos = np.stack([seg[:, use, ia].mean(axis=1, dtype=np.float64), seg[:, use, ib].mean(axis=1, dtype=np.float64)], axis=1)[ok]
    t = np.flatnonzero(ok) / float(fps)
    t = t - t.mean()
    return (t @ (pos - pos.mean(axis=0))) / float(t @ t)


def find_loop(
    joints: np.ndarray,
    valid: np.ndarray,
    params: GraphParams,
    *,
    candidate: np.ndarray | None = None,
    joint_mask: np.ndarray | None = None,
) -> LoopSearch:
    """Choose the self-loop of one motion.

    Parameters
    ----------
    joints : ndarray of shape (F, J, 3)
        Joint positions (not changed).
    valid : ndarray of shape (F,), bool
        Frames with a skeleton; DistMotion windows must lie in valid frames.
    params : GraphParams
        ``params.loops`` rules, ``params.window`` (N), ``params.fps``, ``params.splice.n``.
    candidate : ndarray of shape (F,), bool, optional
        Frames allowed as p or q (valid and not excluded by repair); default ``valid``.
    joint_mask : ndarray of shape (J,), bool, optional
        Joints that take part (default: all).

    Returns
    -------
    LoopSearch
    """
    lp = params.loops
    N, fps, n = params.window, params.fps, params.splice.n
    X = np.asarray(joints)
    F = X.shape[0]
    v = np.asarray(valid, dtype=bool)
    cand = v if candidate is None else (np.asarray(candidate, dtype=bool) & v)
    J_used = int(X.shape[1] if joint_mask is None else np.count_nonzero(joint_mask))
    max_period = int(min(F - 1, round(lp.max_period_s * fps)))
    act = analyse_activity(X, v, fps, joint_mask=joint_mask, min_period=max(2, N), max_period=max(max_period, 3))
    up = params.align.up_axis
    travel = float(np.linalg.norm(travel_velocity(X, v, act.active, fps, joint_mask=joint_mask, up_axis=up)))
    aligned = travel >= lp.travel_min_speed  # never with the paper's inf

    # a loop must leave room for its own splice: out-frames q-n+1..q after in-frames p+1..p+n
    min_lag = max(int(math.ceil(lp.min_length_s * fps)), 2 * n + 2, 2)
    if lp.min_period_fraction > 0 and act.period is not None:
        min_lag = max(min_lag, int(math.ceil(lp.min_period_fraction * act.period)))
    max_lag = F - 1 if math.isinf(lp.max_length_s) else int(min(F - 1, math.floor(lp.max_length_s * fps)))
    if J_used == 0 or not cand.any():
        return LoopSearch(None, act, min_lag, max_lag, 0, "the motion has no tracked frame (or no joint) that could end a loop", travel, aligned)
    if max_lag < min_lag:
        return LoopSearch(None, act, min_lag, max_lag, 0, f"the motion ({F} frames) is shorter than the shortest loop allowed ({min_lag} frames)",
                          travel, aligned)

    if lp.activity_fraction > 0 and act.active_level <= 1e-9:
        return LoopSearch(None, act, min_lag, max_lag, 0, "no frame pair qualifies: the motion does not move, and a loop must hold movement",
                          travel, aligned)
    ok_from, ok_to = splice_ready(v, n)
    rowok = cand.copy()
    rowok[:-1] &= ok_to[1:]  # loop start p + 1 opens the junction's far side
    rowok[-1] = False
    colok = cand & ok_from  # loop end q closes it
    if lp.activity_fraction > 0 or lp.within_active_part:
        a, b = act.active
    if lp.within_active_part:
        rowok[: a] = False
        rowok[b + 1 :] = False
        colok[: a] = False
        colok[b + 1 :] = False
    csum = np.concatenate(([0.0], np.cumsum(act.speed)))
    bad = np.concatenate(([0], np.cumsum(~v)))  # untracked frames inside a loop are shown by the player
    need_speed = lp.activity_fraction * act.active_level if lp.activity_fraction > 0 else 0.0
    max_cost = lp.max_cost_per_joint * J_used
    r = N if lp.require_local_minimum else 0

    L = max_lag - min_lag + 1
    budget = _BAND_BUDGET // 2 if aligned else _BAND_BUDGET  # the aligned band is float64
    chunk = max(_MIN_CHUNK, budget // max(L, 1) - L)
    if (min(F, chunk) + L) * L > 2 * budget:
        raise ValueError(
            f"searching loops of up to {max_lag} frames in a {F}-frame motion would hold a band of "
            f"{L} lags x {F} rows; set loops.max_length_s (now {lp.max_length_s}) to bound the loop length"
        )
    best = (math.inf, -1, -1, math.inf)  # score, p, q, cost
    top: list[tuple[float, int, int, float]] = []  # the cheapest few by score, for the seam check
    count = 0
    lags = np.arange(min_lag, max_lag + 1)
    W = (lags / F) ** lp.weight_exponent if lp.weight_exponent > 0 else np.ones(L)
    for p0 in range(0, F, chunk):
        p1 = min(F, p0 + chunk)
        # rows p0 - r .. p1 + r, and enough frames after them for the longest lag's window
        s0 = max(0, p0 - r - N)
        s1 = min(F, p1 + r + max_lag + N + 1)
        lag_lo, lag_hi = max(1, min_lag - r), max_lag + r
        if aligned:
            band = aligned_dist_motion_band(X[s0:s1], v[s0:s1], N, joint_mask, min_lag=lag_lo, max_lag=lag_hi, up_axis=up)
        else:
            band = dist_motion_band(X[s0:s1], v[s0:s1], N, joint_mask, min_lag=lag_lo, max_lag=lag_hi)
        g0, g1 = max(0, p0 - r), min(F, p1 + r)
        D = band[g0 - s0 : g1 - s0]  # float32 in place (as the kernel returns it), float64 aligned
        if r:
            is_min = (minimum_filter(D, size=2 * r + 1, mode="constant", cval=np.inf) >= D) & np.isfinite(D)
        else:
            is_min = np.isfinite(D)
        off = min_lag - lag_lo
        rows = np.arange(p0, p1)
        Dc = D[p0 - g0 : p1 - g0, off : off + L]
        ok = is_min[p0 - g0 : p1 - g0, off : off + L] & (Dc <= max_cost)
        # the remaining rules only on the (sparse) pairs that passed so far
        ii, jj = np.nonzero(ok)
        P_ = rows[ii]
        Q_ = P_ + lags[jj]
        keep = Q_ < F
        ii, jj, P_, Q_ = ii[keep], jj[keep], P_[keep], Q_[keep]
        keep = rowok[P_] & colok[Q_]
        if lp.max_untracked_share < 1:
            keep &= (bad[Q_ + 1] - bad[P_ + 1]) <= lp.max_untracked_share * lags[jj]
        if need_speed > 0:
            keep &= (csum[Q_ + 1] - csum[P_ + 1]) / lags[jj] >= need_speed
        ii, jj, P_, Q_ = ii[keep], jj[keep], P_[keep], Q_[keep]
        count += len(ii)
        if not len(ii):
            continue
        score = Dc[ii, jj].astype(np.float64) * W[jj]
        k = int(np.argmin(score))
        if score[k] < best[0]:
            best = (float(score[k]), int(P_[k]), int(Q_[k]), float(Dc[ii[k], jj[k]]))
        if math.isfinite(lp.max_seam_jerk):
            for k in np.argsort(score, kind="stable")[:_SEAM_CANDIDATES]:
                top.append((float(score[k]), int(P_[k]), int(Q_[k]), float(Dc[ii[k], jj[k]])))
            top = sorted(top)[:_SEAM_CANDIDATES]
    if best[1] < 0:
        why = _no_loop_reason(lp, act, min_lag, max_lag, travel if aligned else None)
        return LoopSearch(None, act, min_lag, max_lag, 0, why, travel, aligned)
    mask = np.ones(X.shape[1], dtype=bool) if joint_mask is None else np.asarray(joint_mask, dtype=bool)

    def loop_of(p: int, q: int, cost: float) -> Loop:
        alignment = None
        if aligned:
            # the transform of the window at p (shown after the junction) onto the window at q
            _, T, planes = aligned_dist_motion(X, v, X, v, N, mask, np.array([q]), np.array([p]), up_axis=up)
            alignment = alignment_from_pair(T[0, 0], planes, up)
        return Loop(p, q, cost, alignment)

    chosen = loop_of(best[1], best[2], best[3])
    if math.isfinite(lp.max_seam_jerk) and top:
        # the best candidate whose own junction splices as smoothly as the capture moves (the
        # motion's own 95th percentile of acceleration), else the best
        ref = accel_reference([X], [v], mask[None, :])
        for _, p, q, cost in top:
            cand_loop = chosen if (p, q) == (chosen.p, chosen.q) else loop_of(p, q, cost)
            sp = make_splice(0, X, v, cand_loop.end, 0, X, v, cand_loop.start, n, params.splice.kind, cand_loop.alignment)
            if seam_jerk(X, X, sp, ref, mask)[1] <= lp.max_seam_jerk:
                chosen = cand_loop
                break
    return LoopSearch(chosen, act, min_lag, max_lag, count, "", travel, aligned)


def _no_loop_reason(lp, act: Activity, min_lag: int, max_lag: int, travel: float | None = None) -> str:
    parts = [f"no frame pair {min_lag}..{max_lag} frames apart passed every rule"]
    if lp.require_local_minimum:
        parts.append("local minimum of DistMotion")
    if math.isfinite(lp.max_cost_per_joint):
        parts.append(f"DistMotion <= {lp.max_cost_per_joint} m per joint")
    if lp.activity_fraction > 0:
        parts.append(f"movement >= {lp.activity_fraction} x the active part's")
    if lp.within_active_part:
        parts.append(f"inside the active part (frames {act.active[0]}..{act.active[1]})")
    why = parts[0] + (": " + ", ".join(parts[1:]) if len(parts) > 1 else "")
    if travel is not None:
        why += f" (windows compared after floor alignment: the motion travels at {travel:.2f} m/s)"
    return why
