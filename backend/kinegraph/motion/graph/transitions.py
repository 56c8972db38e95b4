"""Transition edges between two motions (paper 4.2 and what the product adds to it).

A transition (p in A, q in B) means: after showing A's frame p the player shows B's frame q + 1;
graph.json holds ``{from, to, from_frame: p, to_frame: q + 1, cost, n}``, cost = DistMotion(p, q).

The paper keeps, for every ordered pair, the single pair of least DistMotion over all frames,
if it is under a threshold. With the default parameters the search covers what the playback
model (docs/graph-json.md "Playback", ``playback.py``) can play: a transition may leave anywhere
from the source loop onward (up to ``leave_after_loop_s`` past its end) and land anywhere that
leads into the target loop by playing forward (from ``land_before_loop_s`` before its start); a
motion without a loop is played through, so transitions land in its first part and leave from
its tail (``oneshot_land_share``, ``oneshot_leave_share`` of its movement). Up to
``max_per_pair`` separated local minima under the threshold are kept per ordered pair. With
``select="latency"`` they are chosen greedily by how much each shortens the wait of a tap at a
random moment of the source's idle playing (its loop pass) until the target is reached
(``playback.py``'s waits), ties by cost: an exit inside the loop (answered within one pass)
beats one in the take's tail, a landing near the target's loop beats one in its idle head, and
exits spread round the loop beat exits side by side. Bounding the ranges around the loops keeps
an hour of motion cheap: the work is the sum of range products, not of motion-length products.

Frames near a loop's junction are left out so a transition's spliced frames never overlap the
loop's own (see ``search_ranges``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from kinegraph.motion.graph.activity import joint_speed
from kinegraph.motion.cancel import check
from kinegraph.motion.graph.align import Alignment, aligned_dist_motion, aligned_dist_motion_bounded, alignment_from_pair, pair_alignment
from kinegraph.motion.graph.distance import dist_motion
from kinegraph.motion.graph.loops import Loop, splice_ready
from kinegraph.motion.params import GraphParams
from kinegraph.motion.graph.quality import accel_reference, seam_jerk_after
from kinegraph.motion.graph.splice import make_splice
from kinegraph.motion.graph.transition_select import local_minima, select, select_latency, tap_frames

__all__ = ["Transition", "Query", "search_ranges", "motion_ranges", "find_transitions", "pair_search", "pair_candidates", "pair_cost", "in_loop", "seam_after", "seam_ok"]

#: Side of the square blocks of the all-frames search, frames.
_BLOCK = 2048


@dataclass(frozen=True)
class Transition:
    """After frame ``p`` of motion ``source`` the player shows frame ``q + 1`` of ``target``.

    Attributes
    ----------
    source, target : int
        Motion indices.
    p, q : int
        The matched pair.
    cost : float
        DistMotion(p, q), metres summed over joints (after floor alignment when it is on).
    alignment : Alignment or None
        Maps the target's coordinates into the source's (None: identity).
    n : int or None
        Splice half-width of this edge (None: the graph's ``params.splice.n``).
    synthesized : bool
        A bridge (``bridges.py``): its cost may exceed the threshold.
    purpose : str
        Why a bridge was added: "join" (to connect motions that could not reach one another) or
        "shortcut" (to shorten switch waits); "skip" for a found transition within one motion
        (``skips.find_skips``: source == target); "" for a found transition between two motions.
    """

    source: int
    target: int
    p: int
    q: int
    cost: float
    alignment: Alignment | None = None
    n: int | None = None
    synthesized: bool = False
    purpose: str = ""

    @property
    def from_frame(self) -> int:
        return self.p

    @classmethod
    def from_frames(cls, source: int, target: int, from_frame: int, to_frame: int, cost: float, **kw) -> "Transition":
        """The transition of graph.json's ``from_frame``/``to_frame`` (the one place the ±1 to
        (p, q) is made); ``kw`` as the other attributes."""
        return cls(source, target, int(from_frame), int(to_frame) - 1, float(cost), **kw)

    @property
    def skip(self) -> bool:
        """A jump within one motion (``skips.find_skips``), not a way to another motion."""
        return self.source == self.target

    @property
    def to_frame(self) -> int:
        return self.q + 1

    def half_width(self, default: int) -> int:
        """Splice half-width of this edge (``default`` when the edge does not say)."""
        return default if self.n is None else int(self.n)


def _cumulative_movement(joints: np.ndarray, valid: np.ndarray, mask: np.ndarray | None) -> np.ndarray:
    """Share of the motion's joint movement shown up to and including each frame (0..1)."""
    s = joint_speed(joints, valid, mask)
    tot = float(s.sum())
    if tot <= 0:
        return np.linspace(0.0, 1.0, len(s)) if len(s) > 1 else np.ones(len(s))
    return np.cumsum(s) / tot


def search_ranges(
    F: int, loop: Loop | None, n: int, params: GraphParams, *, cumulative: np.ndarray | None = None, loop_n: int | None = None
) -> tuple[tuple[int, int], tuple[int, int]]:
    """Frames a transition of half-width n may leave from (from_frame) and land on (to_frame).

    Parameters
    ----------
    F : int
        Frames of the motion.
    loop : Loop or None
        The motion's loop.
    n : int
        Splice half-width of the edge searched.
    params : GraphParams
        ``params.transitions`` ranges; ``params.splice.n`` is the loop's own half-width.
    cumulative : ndarray of shape (F,), optional
        ``_cumulative_movement`` of the motion, for the one-shot shares of a motion without a loop.
    loop_n : int, optional
        Half-width of the loop's splice (default ``params.splice.n``).

    Returns
    -------
    (leave_lo, leave_hi), (land_lo, land_hi)
        Inclusive ranges of from_frame and to_frame (a range with hi < lo is empty). With a loop
        (start s, end e, half-width n_L) the entry ``from_frame - n + 1`` lies after the loop
        splice's frames and the landing ``to_frame + n - 1`` before them, so the player can still
        take the loop after landing and an edge never overlaps the loop's own spliced frames.
    """
    tp = params.transitions
    if not tp.playable_only:
        return (0, F - 1), (0, F - 1)
    fps = params.fps
    if loop is not None:
        s, e = loop.start, loop.end
        nl = params.splice.n if loop_n is None else int(loop_n)
        leave_lo = s + max(nl, 1) + n - 1
        leave_hi = min(F - 1, e + int(round(tp.leave_after_loop_s * fps)))
        land_lo = max(0, s - int(round(tp.land_before_loop_s * fps)))
        land_hi = e - nl + 1 - max(n, 1)
        return (leave_lo, leave_hi), (land_lo, land_hi)
    if cumulative is None or (tp.oneshot_land_share >= 1 and tp.oneshot_leave_share <= 0):
        return (0, F - 1), (0, F - 1)
    c = np.asarray(cumulative, dtype=np.float64)
    land_hi = int(np.searchsorted(c, tp.oneshot_land_share, side="right")) - 1 if tp.oneshot_land_share < 1 else F - 1
    leave_lo = int(np.searchsorted(c, tp.oneshot_leave_share, side="left")) if tp.oneshot_leave_share > 0 else 0
    return (min(leave_lo, F - 1), F - 1), (0, max(land_hi, 0))


def in_loop(t: Transition, loops: list[Loop | None]) -> bool:
    """Whether t leaves inside its source's loop and lands inside its target's (loop-to-loop);
    an end in a motion without a loop counts as inside."""
    a, b = loops[t.source], loops[t.target]
    return (a is None or a.start <= t.from_frame <= a.end) and (b is None or b.start <= t.to_frame <= b.end)


def seam_after(t: Transition, joints, valid, masks, params: GraphParams, ref: float) -> float:
    """Seam jerk after splicing of transition ``t`` (its own half-width and floor transform;
    ``quality.seam_jerk`` against the capture's reference ``ref``), inf where it is undefined."""
    sp = make_splice(t.source, joints[t.source], valid[t.source], t.from_frame, t.target, joints[t.target], valid[t.target],
                     t.to_frame, t.half_width(params.splice.n), params.splice.kind, t.alignment)
    after = seam_jerk_after(joints[t.source], joints[t.target], sp, ref, masks[t.source] & masks[t.target])
    return float(after) if np.isfinite(after) else math.inf


def seam_ok(t: Transition, joints, valid, masks, params: GraphParams, ref: float) -> bool:
    """Whether ``t`` splices with a seam jerk of at most ``bridges.max_seam_jerk`` (1.0: as smooth
    as the capture moves): the limit bridges, skips and early exits are held to."""
    return seam_after(t, joints, valid, masks, params, ref) <= params.bridges.max_seam_jerk


def _smooth_enough(a: int, b: int, joints, valid, masks, params: GraphParams, ref: float) -> Callable[[int, int], bool]:
    """``Query.accept`` for early exits from a to b: the pair (p, q = to_frame - 1) passes
    ``seam_ok`` with its own floor transform."""
    mask = masks[a] & masks[b]
    seen: dict[tuple[int, int], bool] = {}  # the search asks about some pairs more than once

    def accept(p: int, q: int) -> bool:
        if (p, q) not in seen:
            al = pair_alignment(joints[a], valid[a], joints[b], valid[b], params.window, mask, p, q, up_axis=params.align.up_axis)[1] \
                if params.align.enabled else None
            seen[(p, q)] = seam_ok(Transition(a, b, p, q, 0.0, al, n=params.splice.n), joints, valid, masks, params, ref)
        return seen[(p, q)]

    return accept


@dataclass(frozen=True)
class Query:
    """What to take from one ordered pair's DistMotion (``pair_search``).

    Attributes
    ----------
    n : int
        Splice half-width the edge needs room for.
    max_cost_per_joint : float
        Keep candidates at most this DistMotion per joint, metres.
    rows, cols : (int, int)
        Inclusive ranges of from_frame p and of q = to_frame - 1 (inside the searched ones).
    min_cost_per_joint : float
        Keep only candidates above this (bridges: above the threshold).
    holds : bool
        Skips within one motion (A is B): also keep, per source frame p, the far end of the hold
        that starts at p: the last q of the unbroken run p + 1, p + 2, ... whose DistMotion to p
        is at most ``max_cost_per_joint`` (the pose held from p to q). Inside a held pose
        DistMotion grows smoothly away from the diagonal and has no local minimum there, so
        without these a skip could not jump over a hold.
    early : bool
        Also keep, for each local minimum (p, q), the earliest source frame p' of the unbroken run
        p', p' + 1, ..., p whose DistMotion to q stays at most ``max_cost_per_joint``: the first
        moment the source comes close enough to q on its way into the best match (a body settling
        into the rest stance at the end of a take). Latency selection may prefer it: it leaves
        sooner, at a cost still under the threshold. With ``accept`` (p, q) -> bool, the earliest
        accepted frame of the run (find_transitions: whose splice is smooth enough).
    """

    n: int
    max_cost_per_joint: float
    rows: tuple[int, int]
    cols: tuple[int, int]
    min_cost_per_joint: float = -math.inf
    holds: bool = False
    early: bool = False
    accept: Callable[[int, int], bool] | None = None


def pair_search(A, va, ca, B, vb, cb, rows, cols, params: GraphParams, mask, J_used, queries: list[Query]
                ) -> list[tuple[list[tuple[float, int, int]], dict]]:
    """Candidate pairs (cost, p, q) of one ordered pair for several queries from one DistMotion.

    DistMotion (floor-aligned when ``params.align.enabled``) is computed once over ``rows`` x
    ``cols`` (from_frame p, q = to_frame - 1; inclusive), in blocks of 2048 x 2048 with a halo for
    the local-minimum test, and each query keeps the local minima (with
    ``transitions.require_local_minimum``) within its own ranges and cost limits whose splice
    frames are tracked. Returns, per query, the candidates and the floor alignment of each (by
    (p, q)) when alignment is on.
    """
    tp = params.transitions
    N = params.window
    r = N if tp.require_local_minimum else 0
    out: list[tuple[list[tuple[float, int, int]], dict]] = [([], {}) for _ in queries]
    prepared = []
    for qu in queries:
        ok_from, _ = splice_ready(va, qu.n)
        _, ok_to = splice_ready(vb, qu.n)
        colok = np.zeros(len(vb), dtype=bool)
        colok[:-1] = cb[:-1] & ok_to[1:]  # q is matched, q + 1 is shown first
        prepared.append((ca & ok_from, colok, qu.max_cost_per_joint * J_used, qu.min_cost_per_joint * J_used))
    (r0, r1), (c0, c1) = rows, cols  # inclusive
    if r1 < r0 or c1 < c0 or not queries:
        return out
    limit = max(p[2] for p in prepared)
    for b0 in range(r0, r1 + 1, _BLOCK):
        b1 = min(r1, b0 + _BLOCK - 1)
        for d0 in range(c0, c1 + 1, _BLOCK):
            d1 = min(c1, d0 + _BLOCK - 1)
            # a halo of r frames so local minima at block edges are judged correctly
            g0, g1 = max(r0, b0 - r), min(r1, b1 + r)
            h0, h1 = max(c0, d0 - r), min(c1, d1 + r)
            if params.align.enabled:
                # pairs above every query's limit are left at +inf unevaluated: they pass no query,
                # and a local minimum under a limit stays one (its neighbours are above it)
                D, _ = aligned_dist_motion_bounded(A, va, B, vb, N, mask, (g0, g1), (h0, h1), limit=limit,
                                                   up_axis=params.align.up_axis)
            else:
                D = dist_motion(A, va, B, vb, N, mask, rows=(g0, g1 + 1), cols=(h0, h1 + 1)).astype(np.float64)
            is_min = local_minima(D, r, limit)
            ri = np.arange(g0, g1 + 1)
            ci = np.arange(h0, h1 + 1)
            for k, (qu, (rowok, colok, max_cost, min_cost)) in enumerate(zip(queries, prepared)):
                rsel = rowok[g0 : g1 + 1] & (ri >= max(b0, qu.rows[0])) & (ri <= min(b1, qu.rows[1]))
                csel = colok[h0 : h1 + 1] & (ci >= max(d0, qu.cols[0])) & (ci <= min(d1, qu.cols[1]))
                if not rsel.any() or not csel.any():
                    continue
                ok = is_min & (D <= max_cost) & (D > min_cost) & rsel[:, None] & csel[None, :]
                if not ok.any():
                    continue
                if not tp.require_local_minimum:
                    # without local minima every entry qualifies: keep the best per source frame
                    Dm = np.where(ok, D, np.inf)
                    jj = np.argmin(Dm, axis=1)
                    ii = np.flatnonzero(np.isfinite(Dm[np.arange(len(jj)), jj]))
                    pairs = [(ii_, jj[ii_]) for ii_ in ii]
                else:
                    pairs = list(zip(*np.nonzero(ok)))
                if qu.early:
                    acc = None if qu.accept is None else (lambda i, j, _a=qu.accept: _a(g0 + i, h0 + j))
                    pairs = pairs + _run_starts(D, pairs, max_cost, rsel, acc)
                if qu.holds:
                    pairs = pairs + _hold_ends(D, ri, ci, max_cost, rsel, csel)
                cands, aligns = out[k]
                for i, j in pairs:
                    p, q = g0 + int(i), h0 + int(j)
                    cands.append((float(D[i, j]), p, q))
                    if params.align.enabled and (p, q) not in aligns:
                        aligns[(p, q)] = pair_alignment(A, va, B, vb, N, mask, p, q, up_axis=params.align.up_axis)[1]
    return out


def _run_starts(D: np.ndarray, pairs, max_cost: float, rsel: np.ndarray, accept=None) -> list[tuple[int, int]]:
    """Block indices (i', j) of the earliest rows of the runs into the minima ``pairs``
    (``Query.early``): for each (i, j), the least i' <= i with rows i'..i all selected and
    DistMotion(row, j) at most max_cost (a run cut by the block's edge starts there), moved
    later while ``accept(i', j)`` refuses it; none where i' = i."""
    out = []
    seen = set()
    for i, j in pairs:
        i, j = int(i), int(j)
        s = i
        while s > 0 and rsel[s - 1] and D[s - 1, j] <= max_cost:
            s -= 1
        while s < i and accept is not None and not accept(s, j):
            s += 1
        if s < i and (s, j) not in seen:
            seen.add((s, j))
            out.append((s, j))
    return out


def _hold_ends(D: np.ndarray, ri: np.ndarray, ci: np.ndarray, max_cost: float, rsel: np.ndarray, csel: np.ndarray) -> list[tuple[int, int]]:
    """Block indices (i, j) of the far ends of holds (``Query.holds``): for each selected row
    p = ri[i], the last selected column q = ci[j] of the run q = p + 1, p + 2, ... inside the
    block along which DistMotion(p, q) stays at most max_cost (a run cut by the block's edge ends
    there)."""
    out = []
    under = D <= max_cost
    for i in np.flatnonzero(rsel):
        j0 = int(ri[i]) + 1 - int(ci[0])
        if j0 < 0 or j0 >= len(ci) or not under[i, j0]:
            continue
        broken = np.flatnonzero(~under[i, j0:])
        j1 = j0 + (int(broken[0]) if len(broken) else len(ci) - j0)  # first column past the run
        ok = np.flatnonzero(csel[j0:j1])
        if len(ok):
            out.append((int(i), j0 + int(ok[-1])))
    return out


def pair_candidates(
    A, va, ca, B, vb, cb, rows, cols, params: GraphParams, mask, J_used, *, n: int | None = None, max_cost_per_joint: float | None = None
) -> tuple[list[tuple[float, int, int]], dict]:
    """Candidate pairs (cost, p, q) of one ordered pair inside the given frame ranges.

    ``rows`` are from_frame p and ``cols`` q = to_frame - 1 (inclusive ranges); ``n`` the splice
    half-width the edge needs room for (default ``params.splice.n``); ``max_cost_per_joint`` the
    threshold (default ``params.transitions.max_cost_per_joint``). Returns the candidates and the
    floor alignment of each (by (p, q)) when alignment is on.
    """
    n = params.splice.n if n is None else int(n)
    mc = params.transitions.max_cost_per_joint if max_cost_per_joint is None else max_cost_per_joint
    return pair_search(A, va, ca, B, vb, cb, rows, cols, params, mask, J_used, [Query(n, mc, rows, cols)])[0]


def find_transitions(
    joints: list[np.ndarray],
    valid: list[np.ndarray],
    candidate: list[np.ndarray],
    loops: list[Loop | None],
    joint_masks: np.ndarray,
    params: GraphParams,
    *,
    progress=None,
    cancel=None,
) -> list[Transition]:
    """Transitions between every ordered pair of motions.

    Parameters
    ----------
    joints : list of ndarray of shape (F_i, J, 3)
    valid : list of ndarray of shape (F_i,), bool
    candidate : list of ndarray of shape (F_i,), bool
        Frames allowed as p or q.
    loops : list of Loop or None
    joint_masks : ndarray of shape (M, J), bool
        Joints present in each motion; a pair uses the joints present in both.
    params : GraphParams
    progress : callable(fraction), optional
    cancel : callable() -> bool, optional
        Checked between pairs; ``Cancelled`` is raised when it returns True.

    Returns
    -------
    list of Transition, ordered by (source, target, p); each with ``n = params.splice.n``
    """
    tp = params.transitions
    n = params.splice.n
    M = len(joints)
    sep = int(round(tp.min_separation_s * params.fps))
    out: list[Transition] = []
    ranges = motion_ranges(joints, valid, loops, joint_masks, params, n)
    pairs = [(a, b) for a in range(M) for b in range(M) if a != b]
    ref = accel_reference(joints, valid, joint_masks) if tp.early_exits else None
    for k, (a, b) in enumerate(pairs):
        check(cancel, "the transition search")
        A, B = joints[a], joints[b]
        mask = joint_masks[a] & joint_masks[b]
        J_used = int(np.count_nonzero(mask))
        if J_used == 0:
            continue
        rows = ranges[a][0]
        land = ranges[b][1]
        cols = (max(land[0] - 1, 0), min(land[1] - 1, len(B) - 2))  # q = to_frame - 1
        cands, aligns = pair_search(A, valid[a], candidate[a], B, valid[b], candidate[b], rows, cols, params, mask, J_used,
                                    [Query(n, tp.max_cost_per_joint, rows, cols, early=tp.early_exits,
                                           accept=_smooth_enough(a, b, joints, valid, joint_masks, params, ref) if tp.early_exits else None)])[0]
        if tp.select == "latency":
            taps = tap_frames(len(A), loops[a], ranges[a][0], ranges[a][1], n)
            chosen = select_latency(cands, tp.max_per_pair, sep, len(A), loops[a], len(B), loops[b], n, n, taps)
        else:
            chosen = select(cands, tp.max_per_pair, sep)
        for cost, p, q in sorted(chosen, key=lambda c: c[1]):
            out.append(Transition(a, b, p, q, cost, aligns.get((p, q)), n=n))
        if progress is not None:
            progress((k + 1) / len(pairs))
    return out


def motion_ranges(joints, valid, loops, joint_masks, params: GraphParams, n: int) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """``search_ranges`` of every motion for edges of half-width n."""
    out = []
    for i, (X, v) in enumerate(zip(joints, valid)):
        cum = _cumulative_movement(X, v, joint_masks[i]) if loops[i] is None else None
        out.append(search_ranges(len(X), loops[i], n, params, cumulative=cum))
    return out


def pair_cost(
    A: np.ndarray, va: np.ndarray, B: np.ndarray, vb: np.ndarray, p: int, q: int, N: int, mask: np.ndarray, *, align: bool, up_axis: int = 1
) -> tuple[float, Alignment | None]:
    """DistMotion of one frame pair (after floor alignment when ``align``), for hand edits.

    Returns ``(cost, alignment)``; cost is +inf when the window is not defined there.
    """
    if align:
        D, T, planes = aligned_dist_motion(A, va, B, vb, N, mask, np.array([p]), np.array([q]), up_axis=up_axis)
        if not np.isfinite(D[0, 0]):
            return math.inf, None
        return float(D[0, 0]), alignment_from_pair(T[0, 0], planes, up_axis)
    D = dist_motion(A, va, B, vb, N, mask, rows=(p, p + 1), cols=(q, q + 1))
    return float(D[0, 0]), None

