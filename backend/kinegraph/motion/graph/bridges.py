"""Bridges: synthesized transitions that keep a motion graph strongly connected (not in the paper).

The transition search (``transitions.py``) keeps only edges under the threshold, and on a real
session some motions may still be unable to reach others: a visitor's tap would do nothing. After
the search, while the playback model (``playback.py``) finds ordered pairs with no way between
them, the builder takes the strongly connected components of "can reach" and adds one edge for a
component that no other reaches (into it) or that reaches no other (out of it): the cheapest such
edge over the same frame ranges the search uses, ignoring the threshold, with the frames where
both takes stand still (the rest stances that begin and end real takes) first. Each addition
removes a source or a sink of the component graph, so at most about twice the number of
components are added.

**Shortcuts.** A graph can be connected and still keep a visitor waiting: on some takes the
exercise poses match no other motion under the threshold, and the only ways out of a loop are at
the rest stance seconds after it. While the median or worst switch latency (over ordered pairs
whose source has a loop: where an idle player spends its time) exceeds ``bridges.latency_median_s``
or ``bridges.latency_worst_s``, ``add_shortcuts`` adds the bridge out of a loop that most lowers
the graph's excess over those targets, among candidates above the threshold and under
``bridges.shortcut_max_cost_per_joint``, as long as bridges stay within ``bridges.max_share`` of
all transitions and each one improves the figures.

A bridge joins poses that differ more than a transition's, so it is spliced over a longer blend:
``bridges.blend_s`` (0.5 s: 2n = 14 frames at 30 fps), the same cubic splice (``splice.py``)
through the n + 1 frames beyond on each side; its clouds are deformed as at every junction. It is
marked ``synthesized`` and reported by ``health``.
"""

from __future__ import annotations

import math

import numpy as np

from kinegraph.motion.graph.activity import active_part, joint_speed
from kinegraph.motion.cancel import check
from kinegraph.motion.graph.align import aligned_dist_motion_bounded, aligned_dist_motion_pairs, pair_alignment
from kinegraph.motion.graph.distance import dist_motion
from kinegraph.motion.graph.loops import Loop, splice_ready
from kinegraph.motion.params import GraphParams
from kinegraph.motion.graph.playback import model_of
from kinegraph.motion.graph.quality import accel_reference
from kinegraph.motion.graph.routes import figures
from kinegraph.motion.graph.transitions import Query, Transition, motion_ranges, pair_search, seam_after, seam_ok

#: Candidates per loop (the best by the wait they save) tried on the graph's figures in each round
#: of ``add_shortcuts``. 2 rather than 1: the second best often helps more pairs onward (on four
#: Kinder-Gator adults 1 left p888 with 5 bridges where 2 found 12 that help); more costs build time.
_TRIALS_PER_LOOP = 2
#: Loops (those missing the targets most) that offer candidates in a round, and candidates tried on
#: the graph's figures per round: bounded so a round costs the same for 9 motions or 20 (each trial
#: plans every ordered pair anew; trying every loop's made a 20-motion session's shortcut phase
#: grow with about the fifth power of the motion count).
_LOOPS_PER_ROUND = 4
_TRIALS_PER_ROUND = 4
#: Weight of the overall figures' excess (seconds) against the sum of the pairs' in a shortcut
#: round's score: large, so a trial that brings the overall median or worst nearer its target wins
#: over one that only helps pairs far beyond it (the targets are on the overall figures).
_FIGURE_WEIGHT = 100.0

__all__ = ["bridge_half_width", "rest_frames", "components", "bridge_queries", "add_bridges", "add_shortcuts"]


def bridge_half_width(params: GraphParams) -> int:
    """Splice half-width n of a bridge: floor(blend_s * fps / 2), at least ``splice.n``."""
    return max(int(params.splice.n), int(math.floor(params.bridges.blend_s * params.fps / 2)))


def rest_frames(joints: np.ndarray, valid: np.ndarray, fps: float, window: int, joint_mask: np.ndarray | None = None) -> np.ndarray:
    """Frames where the person stands still: joint movement averaged over the DistMotion window
    (2N frames) at most half the active part's mean movement per frame."""
    s = joint_speed(joints, valid, joint_mask)
    if len(s) == 0:
        return np.zeros(0, dtype=bool)
    a, b = active_part(s, fps)
    level = float(s[a + 1 : b + 1].mean()) if b > a else float(s.mean())
    w = max(1, 2 * int(window))
    sm = np.convolve(s, np.ones(w) / w, mode="same")
    return (sm <= 0.5 * level) & np.asarray(valid, dtype=bool)


def components(reach: np.ndarray) -> list[list[int]]:
    """Strongly connected components of a transitively closed reach matrix (sorted lists, in
    order of their smallest member)."""
    M = len(reach)
    seen = np.zeros(M, dtype=bool)
    out = []
    for i in range(M):
        if seen[i]:
            continue
        members = [j for j in range(M) if reach[i, j] and reach[j, i]] or [i]
        for j in members:
            seen[j] = True
        out.append(sorted(set(members) | {i}))
    return out


def bridge_queries(joints, valid, loops, joint_masks, params: GraphParams):
    """Per ordered pair out of a loop, the query of its shortcut candidates (above the threshold,
    up to ``bridges.shortcut_max_cost_per_joint``, leaving inside the loop); searched only for the
    loops ``add_shortcuts`` works on. None when there are no shortcuts."""
    bp = params.bridges
    if not bp.enabled or len(joints) < 2 or (bp.latency_median_s <= 0 and bp.latency_worst_s <= 0):
        return None
    n_b = bridge_half_width(params)
    ranges = motion_ranges(joints, valid, loops, joint_masks, params, n_b)
    thr = params.transitions.max_cost_per_joint

    def queries(a: int, b: int) -> list[Query]:
        lp = loops[a]
        if lp is None:
            return []
        rows = (ranges[a][0][0], min(ranges[a][0][1], lp.end))
        land = ranges[b][1]
        cols = (max(land[0] - 1, 0), min(land[1] - 1, len(joints[b]) - 2))
        return [Query(n_b, bp.shortcut_max_cost_per_joint, rows, cols, min_cost_per_joint=thr)]

    return queries


def _join_candidates(A, va, ca, B, vb, cb, rows, cols, params: GraphParams, mask, J: int, n: int, rest_a, rest_b,
                     loop_a: Loop | None = None, loop_b: Loop | None = None, k: int = 12):
    """The join candidates of one ordered pair: the k of least DistMotion among frames where both
    takes stand still; else among those leaving inside the source's loop and landing inside the
    target's (a tap is answered within one pass, and the tablet needs no frames beyond the loops);
    else among all frames. Returns the class (0, 1, 2) and the candidates as (cost, p, q,
    alignment) in cost order.

    Searched by branch and bound on the lower bound of ``align.aligned_dist_motion_bounded``:
    pairs are evaluated in order of their bound until the bound reaches the k-th best found.
    """
    N = params.window
    ok_from, _ = splice_ready(va, n)
    _, ok_to = splice_ready(vb, n)
    (r0, r1), (c0, c1) = rows, cols
    if r1 < r0 or c1 < c0:
        return 2, []
    rowok = (ca & ok_from)[r0 : r1 + 1]
    colok = np.zeros(len(vb), dtype=bool)
    colok[:-1] = cb[:-1] & ok_to[1:]
    colok = colok[c0 : c1 + 1]
    if params.align.enabled:
        _, LB = aligned_dist_motion_bounded(A, va, B, vb, N, mask, rows, cols, limit=-1.0, bound=True, up_axis=params.align.up_axis)
    else:
        LB = dist_motion(A, va, B, vb, N, mask, rows=(r0, r1 + 1), cols=(c0, c1 + 1)).astype(np.float64)
    ok = np.isfinite(LB) & rowok[:, None] & colok[None, :]
    cap = params.bridges.max_cost_per_joint * J
    rest = ok & rest_a[r0 : r1 + 1, None] & rest_b[c0 + 1 : c1 + 2][None, :]  # to_frame = q + 1
    pr, q1 = np.arange(r0, r1 + 1), np.arange(c0, c1 + 1) + 1
    in_a = np.ones(len(pr), bool) if loop_a is None else (pr >= loop_a.start) & (pr <= loop_a.end)
    in_b = np.ones(len(q1), bool) if loop_b is None else (q1 >= loop_b.start) & (q1 <= loop_b.end)
    inside = ok & in_a[:, None] & in_b[None, :]
    for cls, sel in enumerate((rest, inside, ok)):  # rest stances first, then inside the loops
        ii, jj = np.nonzero(sel & (LB <= cap))
        if not len(ii):
            continue
        order = np.argsort(LB[ii, jj], kind="stable")
        ii, jj, lbs = ii[order], jj[order], LB[ii, jj][order]
        P, Q = r0 + ii, c0 + jj
        costs = np.full(len(P), np.inf)
        done = 0
        chunk = 1024
        while done < len(P):  # exact costs in order of the bound, until the bound passes the k-th best
            part = slice(done, min(len(P), done + chunk))
            if params.align.enabled:
                costs[part] = aligned_dist_motion_pairs(A, B, N, mask, P[part], Q[part], up_axis=params.align.up_axis)
            else:
                costs[part] = lbs[part]  # unaligned: the "bound" is DistMotion itself
            done = part.stop
            fin = np.sort(costs[:done])
            if len(fin) >= k and done < len(P) and lbs[done] >= fin[k - 1]:
                break
            chunk *= 2
        top = np.argsort(costs[:done], kind="stable")[:k]
        out = []
        for m in top:
            c = float(costs[m])
            if not (c <= cap):
                break
            p, q = int(P[m]), int(Q[m])
            al = pair_alignment(A, va, B, vb, N, mask, p, q, up_axis=params.align.up_axis)[1] if params.align.enabled else None
            out.append((c, p, q, al))
        if out:
            return cls, out
    return 2, []


def _smoothest(cands: list[Transition], joints, valid, masks, params: GraphParams, ref: float) -> Transition | None:
    """The first candidate (in the order given: cheapest first) whose splice's seam jerk after
    splicing is at most ``bridges.max_seam_jerk``, else the one of least seam jerk."""
    best, best_j = None, np.inf
    for t in cands:
        after = seam_after(t, joints, valid, masks, params, ref)
        if after <= params.bridges.max_seam_jerk:
            return t
        if after < best_j:
            best, best_j = t, after
    return best


def add_bridges(
    joints: list[np.ndarray],
    valid: list[np.ndarray],
    candidate: list[np.ndarray],
    loops: list[Loop | None],
    transitions: list[Transition],
    joint_masks: np.ndarray,
    params: GraphParams,
    *,
    cancel=None,
) -> list[Transition]:
    """The transitions with bridges added until every motion can reach every other (or no
    candidate is left), sorted by (source, target, from_frame).

    Parameters
    ----------
    joints, valid, candidate, loops, joint_masks, params
        As for ``transitions.find_transitions``.
    transitions : list of Transition
        The search's result (not changed).
    cancel : callable() -> bool, optional
        Polled between additions; ``Cancelled`` is raised when it returns True.
    """
    M = len(joints)
    trans = list(transitions)
    if not params.bridges.enabled or M < 2:
        return trans
    n_b = bridge_half_width(params)
    ranges = motion_ranges(joints, valid, loops, joint_masks, params, n_b)
    rest = [rest_frames(X, v, params.fps, params.window, joint_masks[i]) for i, (X, v) in enumerate(zip(joints, valid))]
    ref = accel_reference(joints, valid, joint_masks)
    best_of: dict[tuple[int, int], tuple[tuple[int, float], Transition] | None] = {}

    def best(a: int, b: int):
        if (a, b) in best_of:
            return best_of[(a, b)]
        mask = joint_masks[a] & joint_masks[b]
        J = int(np.count_nonzero(mask))
        found = None
        if J:
            rows = ranges[a][0]
            land = ranges[b][1]
            cols = (max(land[0] - 1, 0), min(land[1] - 1, len(joints[b]) - 2))
            cls, cands = _join_candidates(joints[a], valid[a], candidate[a], joints[b], valid[b], candidate[b], rows, cols, params,
                                          mask, J, n_b, rest[a], rest[b], loops[a], loops[b])
            t = _smoothest([Transition(a, b, p, q, c, al, n=n_b, synthesized=True, purpose="join") for c, p, q, al in cands],
                           joints, valid, joint_masks, params, ref)
            if t is not None:
                found = ((cls, t.cost / J), t)
        best_of[(a, b)] = found
        return found

    n_frames = [len(X) for X in joints]
    for _ in range(3 * M):
        check(cancel, "bridges")
        R = model_of(n_frames, loops, trans, params.splice.n).reach()
        if R.all():
            break
        comps = components(R)
        comp_of = np.zeros(M, dtype=np.int64)
        for ci, c in enumerate(comps):
            comp_of[c] = ci
        C = len(comps)
        CR = np.array([[bool(R[comps[i][0], comps[j][0]]) for j in range(C)] for i in range(C)])
        sinks = [i for i in range(C) if not any(CR[i, j] for j in range(C) if j != i)]
        sources = [j for j in range(C) if not any(CR[i, j] for i in range(C) if i != j)]
        options = []
        for ci in sinks:
            options += [best(a, b) for a in comps[ci] for b in range(M) if comp_of[b] != ci]
        for cj in sources:
            options += [best(a, b) for b in comps[cj] for a in range(M) if comp_of[a] != cj]
        options = [o for o in options if o is not None]
        if not options:
            break
        _, chosen = min(options, key=lambda o: (o[0], o[1].source, o[1].target))
        trans.append(chosen)
        best_of[(chosen.source, chosen.target)] = None  # one join per ordered pair
    return sorted(trans, key=lambda t: (t.source, t.target, t.p))


def _pair_excess(model, a: int, b: int, fps: float, med_target: float, worst_target: float) -> tuple[float, float, float]:
    """How far the pair's median and worst waits to b's first frame exceed the targets (seconds;
    a large number when b cannot be reached), and the two figures."""
    k, med, worst = figures(model.tap_waits(a, b)[1])  # median and max of the finite waits, compiled
    if k == 0:
        return 1e3, np.inf, np.inf
    med, worst = float(med) / fps, float(worst) / fps
    exc = (max(0.0, med - med_target) if med_target > 0 else 0.0) + (max(0.0, worst - worst_target) if worst_target > 0 else 0.0)
    return exc, med, worst


def add_shortcuts(
    joints: list[np.ndarray],
    valid: list[np.ndarray],
    candidate: list[np.ndarray],
    loops: list[Loop | None],
    transitions: list[Transition],
    joint_masks: np.ndarray,
    params: GraphParams,
    *,
    cancel=None,
) -> list[Transition]:
    """The transitions with shortcut bridges added out of loops while the switch-latency targets
    (``bridges.latency_median_s``, ``latency_worst_s``) are missed (module docstring); sorted by
    (source, target, from_frame).

    Each round the ``_LOOPS_PER_ROUND`` loops whose ordered pairs miss the targets most offer their
    ``_TRIALS_PER_LOOP`` candidates that most shorten their tap moments' waits; the
    ``_TRIALS_PER_ROUND`` of those that save most are tried on the graph's figures and the one that
    lowers the total excess most is added. Loops whose offers lower nothing make way for the next
    ones; it stops when no loop is left to offer or the bridge budget is spent.
    """
    bp = params.bridges
    trans = list(transitions)
    M = len(joints)
    looped = [a for a in range(M) if loops[a] is not None]
    queries = bridge_queries(joints, valid, loops, joint_masks, params)
    if queries is None or not looped or (bp.latency_median_s <= 0 and bp.latency_worst_s <= 0):
        return trans
    fps = params.fps
    n_b = bridge_half_width(params)
    n_frames = [len(X) for X in joints]
    sep = max(1, int(round(params.transitions.min_separation_s * fps)))
    pool: dict = {}
    ref = accel_reference(joints, valid, joint_masks)
    shortlist: dict[tuple[int, int], list[Transition]] = {}

    def cands(a: int, c: int) -> list[Transition]:
        if (a, c) in shortlist:
            return shortlist[(a, c)]
        mask = joint_masks[a] & joint_masks[c]
        J = int(np.count_nonzero(mask))
        out: list[Transition] = []
        if J:
            if (a, c) not in pool:
                qs = queries(a, c)
                pool[(a, c)] = pair_search(joints[a], valid[a], candidate[a], joints[c], valid[c], candidate[c], qs[0].rows,
                                           qs[0].cols, params, mask, J, qs) if qs else [([], {})]
            found, aligns = pool[(a, c)][0]
            kept: list[tuple[float, int, int]] = []
            for cost, p, q in sorted(found):
                if all(abs(p - k[1]) >= sep for k in kept):
                    kept.append((cost, p, q))
                    if len(kept) == 6:
                        break
            out = [Transition(a, c, p, q, cost, aligns.get((p, q)), n=n_b, synthesized=True, purpose="shortcut") for cost, p, q in kept]
            # a shortcut is optional: only those whose splice is as smooth as asked
            out = [t for t in out if seam_ok(t, joints, valid, joint_masks, params, ref)]
        shortlist[(a, c)] = out
        return out

    def excess_of(model) -> tuple[float, dict[int, float]]:
        """The graph's excess over the targets: the overall figures' own (the median over pairs of
        the per-pair medians, the worst over pairs; weighted by ``_FIGURE_WEIGHT``) plus every
        pair's, which tells apart trials that leave the overall figures where they are; and the
        pairs' excess per loop."""
        figs = {(a, b): _pair_excess(model, a, b, fps, bp.latency_median_s, bp.latency_worst_s) for a in looped for b in range(M) if b != a}
        per = {a: sum(figs[(a, b)][0] for b in range(M) if b != a) for a in looped}
        total = sum(per.values())
        if figs:
            med = float(np.median([v[1] for v in figs.values()]))
            worst = max(v[2] for v in figs.values())
            if bp.latency_median_s > 0:
                total += _FIGURE_WEIGHT * max(0.0, med - bp.latency_median_s)
            if bp.latency_worst_s > 0:
                total += _FIGURE_WEIGHT * max(0.0, worst - bp.latency_worst_s)
        return total, per

    def _scored(a: int) -> list[tuple[float, Transition]]:
        # score a's candidates by how much they shorten its tap moments' waits (to the target's
        # first frame, what the player minimises), with the graph's routes onward
        taps = model.taps(a)
        f = np.array([x[0] for x in taps], dtype=np.int64)
        r = np.array([x[1] for x in taps], dtype=np.float64)
        others = [b for b in range(M) if b != a]
        old = np.stack([model.tap_waits(a, b)[1] for b in others])  # (targets, taps)
        far = np.where(np.isfinite(old), 0.0, 10.0 * fps)  # what a tap that cannot reach b counts
        reach = np.isfinite(old)
        scored = []
        for c in range(M):
            if c == a:
                continue
            outs = np.array(model.out[c], dtype=np.int64)
            Gc = np.stack([model.G(b)[outs] for b in others])  # (targets, exits of c)
            for t in cands(a, c):
                n = t.half_width(params.splice.n)
                land, span = (t.to_frame + n - 1 if n > 0 else t.to_frame), max(2 * n - 1, 0)
                lead = model.waits(a, f, t.from_frame - n + 1) + r
                onward = np.array([model.wait(c, land, model.trans[u].entry) for u in model.out[c]], dtype=np.float64)
                # per target: steps from the bridge's first frame on (its blend, then the best exit)
                g = span + (np.min(onward[None, :] + Gc, axis=1) if len(outs) else np.full(len(others), np.inf))
                g[others.index(c)] = float(n)
                fin = np.isfinite(g)
                new = np.minimum(old[fin], lead[None, :] + g[fin, None])
                saved = np.where(reach[fin], old[fin] - new, far[fin]).mean(axis=1)  # per target, over the taps
                gain = 0.0
                for v in saved.tolist():  # summed in target order
                    gain += v
                if gain > 0:
                    scored.append((-gain, t.cost, t.target, t.p, t))
        scored.sort(key=lambda x: x[:4])
        return [(-x[0], x[-1]) for x in scored]

    edges: dict = {}  # each transition's playback edge, made once for all the trial models
    model = model_of(n_frames, loops, trans, params.splice.n, edges=edges)
    total, per = excess_of(model)
    tried: set[int] = set()  # loops whose offers lowered nothing
    while total > 1e-9:
        check(cancel, "shortcuts")
        if sum(1 for t in trans if t.synthesized) + 1 > bp.max_share * (sum(1 for t in trans if t.source != t.target) + 1):
            break
        # the loops missing the targets most offer their best few candidates; of those that save
        # most, a few are tried on the graph, and the one that lowers the total excess most is
        # added (the loop whose own excess is largest may have no exit worth a bridge while
        # another's shortcut helps many pairs); trials per round stay bounded as sessions grow
        offering = sorted((k for k in looped if per[k] > 0 and k not in tried), key=lambda k: (-per[k], k))[:_LOOPS_PER_ROUND]
        if not offering:
            break
        offers = sorted(((g, a, t) for a in offering for g, t in _scored(a)[:_TRIALS_PER_LOOP]),
                        key=lambda o: (-o[0], o[1], o[2].target, o[2].p))
        best = None
        for _, _, t in offers[:_TRIALS_PER_ROUND]:
            trial = trans + [t]
            tmodel = model_of(n_frames, loops, trial, params.splice.n, edges=edges).routes_from(model)
            ttotal, tper = excess_of(tmodel)
            if ttotal < total - 1e-9 and (best is None or ttotal < best[0] - 1e-12):
                best = (ttotal, tper, trial, tmodel, t)
        if best is None:
            tried.update(offering)
            continue
        total, per, trans, model, t = best
        shortlist[(t.source, t.target)] = [x for x in shortlist[(t.source, t.target)] if x is not t]
    return sorted(trans, key=lambda t: (t.source, t.target, t.p))
