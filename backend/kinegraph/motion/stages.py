"""The build's stages that hand edits redo: splicing an edge, its seam figures, the graph's
quality figures and the cloud figures of the shown frames. Used by ``pipeline.build_graph`` and
``edits.apply_edits``, so an edited edge is measured exactly as a built one.
"""

from __future__ import annotations

import math

import numpy as np

from kinegraph.motion.clouds.cloud_metrics import cloud_quality
from kinegraph.motion.graph.health import Health
from kinegraph.motion.graph.loops import Loop
from kinegraph.motion.graph.playback import model_of
from kinegraph.motion.graph.quality import seam_jerk, switch_latency
from kinegraph.motion.graph.splice import Splice, make_splice
from kinegraph.motion.graph.transitions import Transition
from kinegraph.motion.params import GraphParams
from kinegraph.motion.types import Motion

__all__ = ["loop_splice", "transition_splice", "edge_quality", "graph_quality", "cloud_figures", "shown_spans"]


def loop_splice(m: Motion, i: int, lp: Loop | None, params: GraphParams) -> Splice | None:
    if lp is None:
        return None
    return make_splice(i, m.joints, m.valid, lp.end, i, m.joints, m.valid, lp.start, params.splice.n, params.splice.kind,
                       lp.alignment)


def transition_splice(motions: list[Motion], t: Transition, params: GraphParams) -> Splice:
    A, B = motions[t.source], motions[t.target]
    return make_splice(t.source, A.joints, A.valid, t.from_frame, t.target, B.joints, B.valid, t.to_frame,
                       t.half_width(params.splice.n), params.splice.kind, t.alignment)


def edge_quality(motions: list[Motion], sp: Splice | None, ref: float, mask: np.ndarray) -> dict | None:
    if sp is None:
        return None
    before, after = seam_jerk(motions[sp.source].joints, motions[sp.target].joints, sp, ref, mask)
    return {"seam_jerk_before": before, "seam_jerk_after": after}


def graph_quality(motions, ids, loops, transitions, loop_q, trans_q, health: Health, params: GraphParams, ref: float) -> dict:
    befores = [q["seam_jerk_before"] for q in list(loop_q) + list(trans_q) if q is not None]
    afters = [q["seam_jerk_after"] for q in list(loop_q) + list(trans_q) if q is not None]
    bridge_afters = [q["seam_jerk_after"] for t, q in zip(transitions, trans_q) if t.synthesized and q is not None]

    def stat(xs, f):
        xs = [x for x in xs if x is not None and math.isfinite(x)]
        return float(f(xs)) if xs else None

    model = model_of([m.n_frames for m in motions], list(loops), list(transitions), params.splice.n)
    lat = switch_latency(model, params.fps)
    lat_list = [{"from": ids[a], "to": ids[b], **{k: ([ids[x] for x in v] if k == "via" else v) for k, v in d.items()}}
                for (a, b), d in sorted(lat.items())]

    # the overall figures are over pairs whose source has a loop: an idle player is in a loop, and
    # a motion without one only plays through once when asked for (its taps are reported apart)
    looped = {a for a in range(len(loops)) if loops[a] is not None}
    idle = {k: v for k, v in lat.items() if k[0] in looped} if looped else dict(lat)
    passing = {k: v for k, v in lat.items() if k[0] not in looped}

    def over(key, f, pairs=idle):
        xs = [v[key] for v in pairs.values() if v[key] is not None]
        return float(f(xs)) if xs else None

    return {
        "accel_p95_m_s2": ref * params.fps ** 2,
        "seam_jerk": {
            "edges": len(befores),
            "before_median": stat(befores, np.median),
            "after_median": stat(afters, np.median),
            "before_max": stat(befores, max),
            "after_max": stat(afters, max),
            "bridges_after_max": stat(bridge_afters, max),
        },
        "latency": lat_list,
        "latency_median_s": over("median_s", np.median),
        "latency_worst_s": over("worst_s", max),
        "loop_latency_median_s": over("loop_median_s", np.median),
        "loop_latency_worst_s": over("loop_worst_s", max),
        "oneshot_latency_median_s": over("median_s", np.median, passing),
        "oneshot_latency_worst_s": over("worst_s", max, passing),
        "reachability": health.reachability,
        "bridges": sum(1 for t in transitions if t.synthesized),
    }


def cloud_figures(motions, repair, lsp, tsp, lq, tq, sclouds, spans, params: GraphParams) -> dict | None:
    """Cloud figures (cloud_metrics.py) into the per-edge quality dicts; the summary, or None."""
    all_sp = [s for s in lsp if s is not None] + list(tsp)
    if not any(m.has_cloud for m in motions):
        return None
    clouds = list(sclouds) if sclouds else [None] * len(all_sp)
    summary, per = cloud_quality(motions, repair, all_sp, clouds, spans, distance=params.repair.distance)
    it = iter(per)
    for q, s in [(lq[i], sp) for i, sp in enumerate(lsp) if sp is not None] + list(zip(tq, tsp)):
        item = next(it)
        if item is not None and q is not None:
            q.update(item)
    return summary


def shown_spans(n_frames: list[int], loops, transitions, params: GraphParams) -> list[tuple[int, int]]:
    """The frames lo..hi a player shows of each motion (``playback.PlaybackModel``)."""
    model = model_of(n_frames, loops, transitions, params.splice.n)
    return list(zip(model.lo, model.hi))
