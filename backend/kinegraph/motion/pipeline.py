"""The whole skeleton motion-graph build as one function: ``build_graph(motions, params)``.

It runs the stages

1. prepare     - map every motion to the Kinect v1 layout, resample to ``params.fps``;
2. candidates  - per motion, frames allowed as loop/transition ends: valid and not ``excluded``
                 (the repair stage passes the frames whose fit error stayed too high);
3. loops       - one self-loop per motion (``loops.find_loop``);
4. transitions - edges between every ordered pair (``transitions.find_transitions``), then the
                 bridges that keep the graph strongly connected (``bridges.add_bridges``);
5. splices     - the 2n spliced frames of every junction (``splice.make_splice``); each records the
                 captured frame (motion, frame) it replaces, for the cloud deformation stage;
6. quality     - seam jerk per edge, switch latency per pair, reachability;
7. health      - reachability, dead ends, unreachable motions, bridges, warnings.

Latency and health follow the playback model (``playback.py``, docs/graph-json.md "Playback").

The result is a ``GraphResult`` (``result.py``: graph.json, ``save``/``load`` through
``io.result_store``); hand corrections are ``edits.apply_edits``; the stages both redo are in
``stages.py``. ``GraphResult`` and ``apply_edits`` are importable from here too.

Inputs are never changed.
"""

from __future__ import annotations

import time
from typing import Callable, Sequence

import numpy as np

from kinegraph.motion.cancel import Cancel, Cancelled, check
from kinegraph.motion.clouds.deform_splices import deform_splices
from kinegraph.motion.clouds.fitting import repair_motions
from kinegraph.motion.clouds.streamed import release_all
from kinegraph.motion.edits import apply_edits
from kinegraph.motion.graph.bridges import add_bridges, add_shortcuts
from kinegraph.motion.graph.loops import Loop, LoopSearch, find_loop
from kinegraph.motion.graph.quality import accel_reference
from kinegraph.motion.graph.skips import drop_idle_skips, find_skips
from kinegraph.motion.graph.transitions import find_transitions, motion_ranges
from kinegraph.motion.io.graph_json import FORMAT
from kinegraph.motion.params import GraphParams
from kinegraph.motion.resample import nearest_frames, resample
from kinegraph.motion.result import GraphResult, result_health
from kinegraph.motion.stages import cloud_figures, edge_quality, graph_quality, loop_splice, shown_spans, transition_splice
from kinegraph.motion.types import Motion

__all__ = ["Cancelled", "GraphResult", "build_graph", "apply_edits", "FORMAT"]

Progress = Callable[[str, float], None]


def build_graph(
    motions: Sequence[Motion],
    params: GraphParams,
    *,
    ids: Sequence[str] | None = None,
    excluded: Sequence[np.ndarray | None] | None = None,
    progress: Progress | None = None,
    cancel: Cancel | None = None,
) -> GraphResult:
    """Build the motion graph of some motions.

    Parameters
    ----------
    motions : sequence of Motion
        The takes (not changed). Any joint set; each is mapped to Kinect v1.
    params : GraphParams
        ``params.preset("default")`` or ``preset("paper")``, possibly with overrides.
    ids : sequence of str, optional
        Motion ids for graph.json (default "m1", "m2", ...).
    excluded : sequence of (ndarray of shape (F_i,), bool, or None), optional
        Frames (at the graph fps) that may not end a loop or a transition, e.g. those whose
        fit error stayed too high after repair.
    progress : callable(stage, fraction), optional
        Called as work advances; stages "prepare", "loops", "transitions", "splices",
        "quality", "health", "done"; fraction in [0, 1] over the whole build.
    cancel : callable() -> bool, optional
        Polled between steps and inside the long ones (the search, bridges, deformation); when it
        returns True the build raises ``kinegraph.motion.cancel.Cancelled``.

    Returns
    -------
    GraphResult
    """
    if not isinstance(params, GraphParams):
        raise TypeError(f"params must be a GraphParams (kinegraph.motion.params.preset(...)), got {type(params).__name__}")
    motions = list(motions)
    if not motions:
        raise ValueError("build_graph needs at least one motion")
    ids_t = _check_ids(ids, len(motions))
    timings: dict[str, float] = {}
    # share of the progress bar per stage; with clouds, repair and deformation take most of the time
    if any(getattr(m, "points", None) is not None for m in motions):
        weights = {"prepare": 0.02, "repair": 0.25, "loops": 0.15, "transitions": 0.2, "splices": 0.02,
                   "deform": 0.3, "quality": 0.03, "cloud_quality": 0.02, "health": 0.01}
    else:
        weights = {"prepare": 0.05, "loops": 0.3, "transitions": 0.45, "splices": 0.05, "quality": 0.1, "health": 0.05}
    done = [0.0]

    def report(stage: str, frac: float) -> None:
        check(cancel, stage)
        if progress is not None:
            progress(stage, min(1.0, done[0] + weights.get(stage, 0.0) * frac))

    def finish(stage: str, t0: float) -> None:
        timings[stage] = time.perf_counter() - t0
        done[0] += weights.get(stage, 0.0)

    t0 = time.perf_counter()
    report("prepare", 0.0)
    prepared = _prepare(motions, params.fps)
    sources = _source_frames(motions, params.fps)
    _check_lengths(prepared, ids_t, params)
    finish("prepare", t0)
    # clouds (fitting.py): skeletons that do not fit their clouds are repaired; frames still
    # above the threshold are no loop/transition candidates
    t0 = time.perf_counter()
    report("repair", 0.0)
    repair = None
    if any(m.has_cloud for m in prepared):
        prepared, repair = repair_motions(prepared, params.repair)
    finish("repair", t0)
    masks = np.stack([m.joint_present for m in prepared])
    cand = _candidates(prepared, excluded)
    if repair is not None:
        cand = [c & ~repair.excluded_mask(i, len(c)) for i, c in enumerate(cand)]

    t0 = time.perf_counter()
    loops: list[Loop | None] = []
    analysis: list[dict] = []
    for i, m in enumerate(prepared):
        report("loops", i / len(prepared))
        s: LoopSearch = find_loop(m.joints, m.valid, params, candidate=cand[i], joint_mask=masks[i])
        loops.append(s.loop)
        analysis.append({
            "active": list(s.activity.active),
            "active_level": s.activity.active_level,
            "period": s.activity.period,
            "loop_lengths_searched": [s.min_lag, s.max_lag],
            "loop_candidates": s.candidates,
            "no_loop_reason": s.reason or None,
            "travels": bool(getattr(s, "aligned", False)),
        })
    finish("loops", t0)

    t0 = time.perf_counter()
    report("transitions", 0.0)

    def tprog(f: float) -> None:
        report("transitions", f)

    pj, pv = [m.joints for m in prepared], [m.valid for m in prepared]
    trans = find_transitions(pj, pv, cand, loops, masks, params, progress=tprog, cancel=cancel)
    trans = find_skips(pj, pv, cand, loops, trans, masks, params, cancel=cancel)
    trans = add_bridges(pj, pv, cand, loops, trans, masks, params, cancel=cancel)
    trans = add_shortcuts(pj, pv, cand, loops, trans, masks, params, cancel=cancel)
    trans = drop_idle_skips([len(X) for X in pj], loops, trans, params.splice.n)
    report("transitions", 1.0)
    for i, (leave, land) in enumerate(motion_ranges([m.joints for m in prepared], [m.valid for m in prepared], loops, masks,
                                                    params, params.splice.n)):
        analysis[i]["leave"], analysis[i]["land"] = list(leave), list(land)
    finish("transitions", t0)

    t0 = time.perf_counter()
    report("splices", 0.0)
    lsp = [loop_splice(m, i, loops[i], params) for i, m in enumerate(prepared)]
    tsp = [transition_splice(prepared, t, params) for t in trans]
    finish("splices", t0)
    # clouds (deform.py): each spliced frame's cloud follows its spliced skeleton
    t0 = time.perf_counter()
    report("deform", 0.0)
    all_sp = [s for s in lsp if s is not None] + list(tsp)
    sclouds = tuple(deform_splices(prepared, all_sp, params.deform, cancel=cancel)) if repair is not None else ()
    release_all(prepared)  # mapped clouds (streamed.py): the spliced frames' pages go back
    finish("deform", t0)

    t0 = time.perf_counter()
    report("quality", 0.0)
    ref = accel_reference([m.joints for m in prepared], [m.valid for m in prepared], masks)
    lq = [edge_quality(prepared, s, ref, masks[i]) for i, s in enumerate(lsp)]
    tq = [edge_quality(prepared, s, ref, masks[t.source] & masks[t.target]) for t, s in zip(trans, tsp)]
    finish("quality", t0)
    # clouds (cloud_metrics.py): fit error of shown frames, shape gap at junctions before/after deformation
    t0 = time.perf_counter()
    spans = shown_spans([m.n_frames for m in prepared], loops, trans, params)
    cloud_q = cloud_figures(prepared, repair, lsp, tsp, lq, tq, sclouds, spans, params) if repair is not None else None
    release_all(prepared)
    finish("cloud_quality", t0)

    t0 = time.perf_counter()
    report("health", 0.0)
    health = result_health(list(ids_t), [m.n_frames for m in prepared], loops, trans, params, masks)
    quality = graph_quality(prepared, ids_t, loops, trans, lq, tq, health, params, ref)
    if cloud_q is not None:
        quality["clouds"] = cloud_q
    finish("health", t0)
    if progress is not None:
        progress("done", 1.0)
    return GraphResult(
        motions=tuple(prepared), ids=ids_t, loops=tuple(loops), transitions=tuple(trans),
        loop_splices=tuple(lsp), transition_splices=tuple(tsp), loop_quality=tuple(lq),
        transition_quality=tuple(tq), quality=quality, health=health, params=params,
        joint_masks=masks, candidates=tuple(cand), analysis=tuple(analysis), timings=timings,
        repair=repair, spliced_clouds=sclouds, source_frames=sources,
    )


# ---------------------------------------------------------------------------- helpers
def _prepare(motions: Sequence[Motion], fps: float) -> list[Motion]:
    out = []
    for m in motions:
        if not isinstance(m, Motion):
            raise TypeError(f"build_graph wants Motion objects, got {type(m).__name__}; load files with kinegraph.motion.io.load_motions")
        v1 = m.to_kinect_v1()
        if abs(v1.fps - fps) > 1e-6 * fps:
            v1 = resample(v1, fps)
        out.append(v1)
    return out


def _source_frames(motions: Sequence[Motion], fps: float) -> tuple[np.ndarray | None, ...]:
    """Per motion, the frame whose cloud each resampled frame shows (``resample.nearest_frames``),
    None where ``_prepare`` does not resample."""
    return tuple(nearest_frames(m, fps) if abs(m.fps - fps) > 1e-6 * fps else None for m in motions)


def _check_lengths(prepared: Sequence[Motion], ids: Sequence[str], params: GraphParams) -> None:
    """Refuse a motion too short for any edge: a junction needs the DistMotion window (2N frames)
    and the splice's 2n + 1 frames on each side of it, so such a motion could only be an island."""
    need = 2 * params.window + 2 * (2 * params.splice.n + 1)
    for mid, m in zip(ids, prepared):
        if m.n_frames < need:
            raise ValueError(
                f"motion {mid} ({m.name!r}) has {m.n_frames} frames at {params.fps:g} fps; a motion needs at least {need} "
                f"({need / params.fps:.2f} s: the DistMotion window of 2N = {2 * params.window} frames and "
                f"2n + 1 = {2 * params.splice.n + 1} splice frames on each side) to join the graph: "
                "leave it out or record a longer take")


def _check_ids(ids: Sequence[str] | None, M: int) -> tuple[str, ...]:
    if ids is None:
        return tuple(f"m{i + 1}" for i in range(M))
    ids = tuple(ids)
    if len(ids) != M:
        raise ValueError(f"{len(ids)} ids for {M} motions; give one id per motion")
    if any(not isinstance(i, str) or not i for i in ids):
        raise ValueError("motion ids must be non-empty strings")
    if len(set(ids)) != M:
        raise ValueError(f"motion ids must be unique, got {list(ids)}")
    return ids


def _candidates(motions: list[Motion], excluded: Sequence[np.ndarray | None] | None) -> list[np.ndarray]:
    if excluded is not None and len(excluded) != len(motions):
        raise ValueError(f"excluded has {len(excluded)} masks for {len(motions)} motions; give one (F,) bool mask (or None) per motion")
    out = []
    for i, m in enumerate(motions):
        c = m.valid.copy()
        if excluded is not None and excluded[i] is not None:
            e = np.asarray(excluded[i], dtype=bool)
            if e.shape != (m.n_frames,):
                raise ValueError(f"excluded mask of motion {i} has shape {e.shape}, expected ({m.n_frames},) after resampling to the graph fps")
            c &= ~e
        out.append(c)
    return out
