"""Skips: transitions within one motion (source == target), from where its idle playing passes
(its loop, and on to its last exit) to a later or earlier frame whose pose matches, so a tap need
not wait for the rest of a loop or for repetitions the take holds before its exit. They are
searched with the transitions' pair search (``transitions.pair_search``) and chosen on the
playback model by how much they shorten waits (docs/method.md "Skips").
"""

from __future__ import annotations

import numpy as np

from kinegraph.motion.cancel import check
from kinegraph.motion.graph.loops import Loop
from kinegraph.motion.graph.playback import Edge, model_of
from kinegraph.motion.graph.quality import accel_reference
from kinegraph.motion.graph.transitions import Query, Transition, motion_ranges, pair_search, seam_ok
from kinegraph.motion.params import GraphParams

__all__ = ["find_skips", "drop_idle_skips"]


def find_skips(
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
    """The transitions with skips added: jumps within one motion, from where its idle playing
    passes (its loop, and on to its last exit) to a frame of the same motion whose pose matches
    (DistMotion under ``transitions.max_cost_per_joint``, a separated local minimum or, with
    ``transitions.skip_holds``, the far end of a held pose (``Query.holds``), at least
    ``skip_min_gap_s`` away), so a tap need not wait for the rest of a loop or for repetitions the
    take holds after it before the exit (Kovar et al. 2002 pair the frames of one motion too).

    Per motion with a loop, up to ``transitions.skips_per_motion`` are chosen greedily: each time
    the candidate whose splice has a seam jerk of at most ``bridges.max_seam_jerk`` (1.0) that most
    lowers the mean, over the loop's tap moments and the other motions, of
    the wait until that motion's first frame (the skip's blend, then the best exit from where it
    lands with the graph's routes onward), ties by cost; none that lowers nothing. Sorted by
    (source, target, from_frame) as ``find_transitions``.
    """
    tp = params.transitions
    trans = list(transitions)
    M = len(joints)
    if tp.skips_per_motion <= 0 or not any(lp is not None for lp in loops):
        return trans
    n = params.splice.n
    gap = max(1, int(round(tp.skip_min_gap_s * params.fps)))
    sep = max(1, int(round(tp.min_separation_s * params.fps)))
    ranges = motion_ranges(joints, valid, loops, joint_masks, params, n)
    model = model_of([len(X) for X in joints], loops, trans, n)
    span = Edge(0, 1, 0, 0, n).span
    ref = accel_reference(joints, valid, joint_masks)
    added: list[Transition] = []
    for a in range(M):
        check(cancel, "the skip search")
        if loops[a] is None or not model.out[a]:
            continue
        mask = joint_masks[a]
        J = int(np.count_nonzero(mask))
        F = len(joints[a])
        (r0, r1), (l0, _) = ranges[a]
        rows = (r0, r1)
        # land before the motion's last exit, so the player plays on to it: a landing past every
        # exit would only reach one by the hard cut of rule 4 (and widen the frames a package holds)
        last_entry = max(model.trans[u].entry for u in model.out[a])
        cols = (max(l0 - 1, 0), min(last_entry - n - 1, F - 2))  # q: lands at q + n, entry >= that + 1
        if J == 0 or r1 < r0 or cols[1] < cols[0]:
            continue
        found, aligns = pair_search(joints[a], valid[a], candidate[a], joints[a], valid[a], candidate[a], rows, cols, params, mask, J,
                                    [Query(n, tp.max_cost_per_joint, rows, cols, holds=tp.skip_holds)])[0]
        found = sorted(set(c for c in found if abs(Transition(a, a, c[1], c[2], c[0]).to_frame - c[1]) >= gap))  # (cost, p, q)
        if not found:
            continue
        taps = model.taps(a)
        f = np.array([x[0] for x in taps], dtype=np.int64)
        r = np.array([x[1] for x in taps], dtype=np.float64)
        others = [b for b in range(M) if b != a]
        big = 10.0 * params.fps * 60.0  # a tap that cannot reach b counts as a very long wait
        cur = np.stack([np.where(np.isfinite(w := model.tap_waits(a, b)[1]), w, big) for b in others])  # (targets, taps)
        outs = model.out[a]
        G = np.stack([model.G(b)[outs] for b in others])  # (targets, exits)
        entries = np.array([model.trans[u].entry for u in outs], dtype=np.int64)
        W = []  # per candidate: (targets, taps) waits through it
        for cost, p, q in found:
            e = Edge(a, p, a, Transition(a, a, p, q, cost).to_frame, n)
            lead = r + model.waits(a, f, e.entry)  # (taps,)
            onward = np.array([model.wait(a, e.land, int(x)) for x in entries])  # (exits,)
            via = span + np.min(onward[None, :] + G, axis=1)  # (targets,)
            W.append(np.where(np.isfinite(lead[None, :] + via[:, None]), lead[None, :] + via[:, None], big))
        W = np.stack(W)  # (candidates, targets, taps)
        P = np.array([c[1] for c in found], dtype=np.int64)
        free = np.ones(len(found), dtype=bool)
        kept = 0
        while kept < tp.skips_per_motion:
            gain = (cur[None] - np.minimum(cur[None], W)).mean(axis=(1, 2))
            gain = np.where(free, gain, -np.inf)
            if not free.any() or gain.max() <= 1e-9:
                break
            c = int(np.flatnonzero(gain >= gain.max() - 1e-12)[0])  # found is sorted by cost: ties go to the cheapest
            cost, p, q = found[c]
            t = Transition(a, a, p, q, cost, aligns.get((p, q)), n=n, purpose="skip")
            if not seam_ok(t, joints, valid, joint_masks, params, ref):  # a jump that shows: try the next best
                free[c] = False
                continue
            added.append(t)
            kept += 1
            cur = np.minimum(cur, W[c])
            free &= np.abs(P - p) >= sep
    return sorted(trans + added, key=lambda t: (t.source, t.target, t.p))


def drop_idle_skips(n_frames: list[int], loops: list[Loop | None], transitions: list[Transition], n: int) -> list[Transition]:
    """The transitions without the skips that no longer shorten any wait of their motion's tap
    moments (the bridges added after ``find_skips`` may serve those taps better), one at a time
    on the playback model of what is kept. Order kept."""
    trans = list(transitions)
    keep, edges = None, {}
    for t in [t for t in trans if t.source == t.target]:
        a = t.source
        rest = [x for x in trans if x is not t]
        keep = model_of(n_frames, loops, trans, n, edges=edges) if keep is None else keep  # the model of what is kept so far
        drop = model_of(n_frames, loops, rest, n, edges=edges)
        if all(np.array_equal(keep.tap_waits(a, b)[1], drop.tap_waits(a, b)[1]) for b in range(len(n_frames)) if b != a):
            trans, keep = rest, drop
    return trans
