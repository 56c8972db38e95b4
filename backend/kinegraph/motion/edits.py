"""Hand corrections of a built graph: ``apply_edits`` gives a new ``GraphResult`` in which only the
changed edges are re-spliced (and their clouds deformed anew); unchanged edges keep their splices,
costs and deformed clouds.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any, Mapping, Sequence

import numpy as np

from kinegraph.motion.cancel import Cancel, check
from kinegraph.motion.clouds.deform_splices import SplicedClouds, deform_splices
from kinegraph.motion.graph.bridges import bridge_half_width
from kinegraph.motion.graph.edit_checks import check_edits, loop_ends
from kinegraph.motion.graph.loops import Loop
from kinegraph.motion.graph.quality import accel_reference
from kinegraph.motion.graph.splice import Splice, junction_ok
from kinegraph.motion.graph.transitions import Transition, pair_cost
from kinegraph.motion.result import GraphResult, result_health
from kinegraph.motion.stages import cloud_figures, edge_quality, graph_quality, loop_splice, shown_spans, transition_splice

__all__ = ["apply_edits"]


def apply_edits(
    result: GraphResult,
    *,
    loops: Mapping[str, Sequence[int] | Mapping[str, int] | None] | None = None,
    transitions: Sequence[Mapping[str, Any]] | None = None,
    cancel: Cancel | None = None,
) -> GraphResult:
    """Hand corrections: a new result in which only the changed edges are re-spliced.

    Parameters
    ----------
    result : GraphResult
        The graph to correct (not changed).
    loops : mapping of motion id to (start, end), {"start", "end"} or None, optional
        New loop ends (graph.json semantics: after ``end`` the player shows ``start``); None removes
        the loop. Motions not named keep theirs.
    transitions : sequence of mappings, optional
        The complete new list of transitions, each ``{"from", "to", "from_frame", "to_frame"}``
        (graph.json semantics). Entries equal to an existing transition keep it, its cost and its
        splice; new or moved ones are measured and spliced. Omitted: transitions are unchanged.
    cancel : callable() -> bool, optional
        Polled between re-spliced edges and between deformed frames; when it returns True,
        ``Cancelled`` is raised.

    Returns
    -------
    GraphResult
        With quality and health recomputed.

    Raises
    ------
    ValueError
        For an unknown motion id, a frame outside the motion, a loop whose start is not before its
        end, or an edge whose DistMotion window or splice frames are not available (too near an
        end of the motion, or untracked frames).
    """
    P = result.params
    n, N = P.splice.n, P.window
    motions = list(result.motions)
    new_loops = list(result.loops)
    new_lsp = list(result.loop_splices)
    new_lq = list(result.loop_quality)
    ref = float(result.quality.get("accel_p95_m_s2") or 0.0) / P.fps ** 2
    if ref <= 0:
        ref = accel_reference([m.joints for m in motions], [m.valid for m in motions], result.joint_masks)
    check_edits({mid: m.n_frames for mid, m in zip(result.ids, motions)}, n, loops=loops, transitions=transitions)
    for mid, spec in (loops or {}).items():
        check(cancel, "re-splicing loops")
        i = result.index(mid)
        m = motions[i]
        if spec is None:
            new_loops[i], new_lsp[i], new_lq[i] = None, None, None
            continue
        s, e = loop_ends(mid, spec)  # ranges were checked by check_edits above
        old = result.loops[i]
        if old is not None and old.start == s and old.end == e:
            continue
        # a motion that travels (a walk) compares its loop ends floor-aligned, as the search did
        travels = bool((result.analysis[i] if result.analysis else {}).get("travels")) or (old is not None and old.alignment is not None)
        cost, lal = pair_cost(m.joints, m.valid, m.joints, m.valid, s - 1, e, N, result.joint_masks[i], align=travels,
                              up_axis=P.align.up_axis)
        if not math.isfinite(cost):
            raise ValueError(f"loop of {mid}: DistMotion is not defined at frames ({s - 1}, {e}): its window of +-{N} frames "
                             "leaves the motion or holds untracked frames; move the loop ends")
        if not junction_ok(m.valid, e, m.valid, s, n):
            raise ValueError(f"loop of {mid}: the splice needs frames {e - 2 * n}..{e} and {s}..{s + 2 * n} tracked and inside the motion")
        lp = Loop.from_frames(s, e, cost, lal)
        new_loops[i] = lp
        new_lsp[i] = loop_splice(m, i, lp, P)
        new_lq[i] = edge_quality(motions, new_lsp[i], ref, result.joint_masks[i])

    if transitions is None:
        new_t, new_tsp, new_tq = list(result.transitions), list(result.transition_splices), list(result.transition_quality)
    else:
        existing = {(t.source, t.target, t.from_frame, t.to_frame): k for k, t in enumerate(result.transitions)}
        new_t, new_tsp, new_tq = [], [], []
        for j, spec in enumerate(transitions):
            check(cancel, "re-splicing transitions")
            a, b = result.index(spec["from"]), result.index(spec["to"])
            p, q1 = int(spec["from_frame"]), int(spec["to_frame"])  # checked by check_edits above
            key = (a, b, p, q1)
            if key in existing:
                k = existing[key]
                new_t.append(result.transitions[k])
                new_tsp.append(result.transition_splices[k])
                new_tq.append(result.transition_quality[k])
                continue
            A, B = motions[a], motions[b]
            mask = result.joint_masks[a] & result.joint_masks[b]
            cost, al = pair_cost(A.joints, A.valid, B.joints, B.valid, p, q1 - 1, N, mask, align=P.align.enabled, up_axis=P.align.up_axis)
            if not math.isfinite(cost):
                raise ValueError(f"transition {j} ({spec['from']}:{p} -> {spec['to']}:{q1}): DistMotion is not defined there: the window of "
                                 f"+-{N} frames leaves a motion or holds untracked frames; move the frames")
            if not junction_ok(A.valid, p, B.valid, q1, n):
                raise ValueError(f"transition {j} ({spec['from']}:{p} -> {spec['to']}:{q1}): the splice needs frames {p - 2 * n}..{p} "
                                 f"of {spec['from']} and {q1}..{q1 + 2 * n} of {spec['to']} tracked and inside the motions")
            # a hand-made edge dearer than the threshold is blended as long as a bridge when it can be
            nt = n
            if P.bridges.enabled and cost / max(int(np.count_nonzero(mask)), 1) > P.transitions.max_cost_per_joint:
                nb = bridge_half_width(P)
                nt = nb if junction_ok(A.valid, p, B.valid, q1, nb) else n
            t = Transition.from_frames(a, b, p, q1, cost, alignment=al, n=nt, purpose="skip" if a == b else "")
            sp = transition_splice(motions, t, P)
            new_t.append(t)
            new_tsp.append(sp)
            new_tq.append(edge_quality(motions, sp, ref, mask))
    health = result_health(list(result.ids), [m.n_frames for m in motions], new_loops, new_t, P, result.joint_masks)
    quality = graph_quality(motions, result.ids, new_loops, new_t, new_lq, new_tq, health, P, ref)
    new_clouds = _respliced_clouds(result, [x for x in new_lsp if x is not None] + list(new_tsp), cancel)
    if new_clouds:  # cloud figures of the edited graph (edited edges' quality dicts are new ones)
        new_lq = [dict(q) if q is not None else None for q in new_lq]
        new_tq = [dict(q) for q in new_tq]
        cq = cloud_figures(motions, result.repair, new_lsp, new_tsp, new_lq, new_tq, new_clouds,
                            shown_spans([m.n_frames for m in motions], new_loops, new_t, P), P)
        if cq is not None:
            quality["clouds"] = cq
    return replace(
        result, loops=tuple(new_loops), transitions=tuple(new_t), loop_splices=tuple(new_lsp),
        transition_splices=tuple(new_tsp), loop_quality=tuple(new_lq), transition_quality=tuple(new_tq),
        quality=quality, health=health, timings={}, spliced_clouds=new_clouds,
    )


def _respliced_clouds(result: GraphResult, splices: list[Splice], cancel: Cancel | None = None) -> tuple[SplicedClouds | None, ...]:
    """Clouds for edited splices: unchanged splices keep theirs, changed ones are deformed anew
    when their motions have clouds (a loaded result has them once ``GraphResult.with_captured_clouds``
    put them back; without them: none, ()). A graph built without any
    splice has no spliced clouds yet; its first hand-made splice is deformed all the same."""
    if not any(m.points is not None for m in result.motions):
        return ()
    old = {s.key: c for s, c in zip(result.splices(), result.spliced_clouds)} if result.spliced_clouds else {}
    out = []
    for s in splices:
        if s.key in old:
            out.append(old[s.key])
        else:
            out.append(deform_splices(result.motions, [s], result.params.deform, cancel=cancel)[0])
    return tuple(out)
