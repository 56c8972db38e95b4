"""The whole skeleton motion-graph build as one function, its result, graph.json and hand edits.

``build_graph(motions, params)`` runs the stages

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

The result is a ``GraphResult``; ``to_json()`` is graph.json (docs/graph-json.md), ``save(dir)``
writes graph.json, the spliced frames and the prepared skeletons, ``load(dir)`` reads them
back. ``apply_edits`` applies hand corrections and re-splices only the edges that changed.

Inputs are never changed.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from kinegraph.motion.graph.align import Alignment
from kinegraph.motion.graph.bridges import add_bridges, add_shortcuts, bridge_half_width
from kinegraph.motion.cancel import Cancel, Cancelled, check
from kinegraph.motion.clouds.cloud_metrics import cloud_quality
from kinegraph.motion.clouds.deform_splices import SplicedClouds, deform_splices
from kinegraph.motion.graph.edit_checks import check_edits, loop_ends
from kinegraph.motion.clouds.fitting import RepairReport, repair_motions
from kinegraph.motion.io.graph_json import FORMAT, check_graph_json
from kinegraph.motion.graph.health import Health, graph_health
from kinegraph.motion.joints import KINECT_V1_NAMES
from kinegraph.motion.graph.loops import Loop, LoopSearch, find_loop
from kinegraph.motion.params import GraphParams, params_from_dict, params_to_dict
from kinegraph.motion.graph.playback import PlaybackModel, model_of
from kinegraph.motion.graph.quality import accel_reference, seam_jerk, switch_latency
from kinegraph.motion.graph.splice import Splice, junction_ok, make_splice
from kinegraph.motion.clouds.streamed import release_all
from kinegraph.motion.graph.skips import drop_idle_skips, find_skips
from kinegraph.motion.graph.transitions import Transition, find_transitions, motion_ranges, pair_cost
from kinegraph.motion.types import Motion

__all__ = ["Cancelled", "GraphResult", "build_graph", "apply_edits", "FORMAT"]

GRAPH_FILE = "graph.json"
SPLICES_FILE = "splices.npz"
SKELETONS_FILE = "skeletons.npz"
CLOUDS_FILE = "spliced_clouds.npz"

Progress = Callable[[str, float], None]


@dataclass(frozen=True, eq=False)
class GraphResult:
    """A built motion graph.

    Attributes
    ----------
    motions : tuple of Motion
        The prepared motions (Kinect v1 layout, ``params.fps``); frame numbers index these.
    ids : tuple of str
        Motion ids ("m1", ... or the ids given).
    loops : tuple of (Loop or None)
        One per motion.
    transitions : tuple of Transition
    loop_splices : tuple of (Splice or None)
        The splice of each motion's loop junction (end -> start).
    transition_splices : tuple of Splice
        One per transition.
    loop_quality, transition_quality : tuple of dict
        Per-edge figures: ``seam_jerk_before``, ``seam_jerk_after``.
    quality : dict
        Graph figures: accel reference, seam jerk summary, latency per pair, reachability.
    health : Health
    params : GraphParams
    joint_masks : ndarray of shape (M, 20), bool
        Kinect v1 joints present in each motion.
    candidates : tuple of ndarray of shape (F_i,), bool
        Frames allowed as loop/transition ends.
    analysis : tuple of dict
        Per motion: active part, period, active level, loop search notes.
    timings : dict
        Seconds per stage.
    repair : RepairReport or None
        Cloud/skeleton repair of the motions with clouds (None: no motion has a cloud).
    spliced_clouds : tuple of (SplicedClouds or None)
        Deformed clouds of each splice, aligned with ``splices()``; empty without clouds.
    """

    motions: tuple[Motion, ...]
    ids: tuple[str, ...]
    loops: tuple[Loop | None, ...]
    transitions: tuple[Transition, ...]
    loop_splices: tuple[Splice | None, ...]
    transition_splices: tuple[Splice, ...]
    loop_quality: tuple[dict | None, ...]
    transition_quality: tuple[dict, ...]
    quality: dict
    health: Health
    params: GraphParams
    joint_masks: np.ndarray
    candidates: tuple[np.ndarray, ...]
    analysis: tuple[dict, ...] = ()
    timings: dict = field(default_factory=dict)
    repair: RepairReport | None = None
    spliced_clouds: tuple[SplicedClouds | None, ...] = ()

    # ------------------------------------------------------------------ lookups
    def index(self, motion_id: str) -> int:
        """Index of a motion id; ``ValueError`` listing the ids when unknown."""
        try:
            return self.ids.index(motion_id)
        except ValueError:
            raise ValueError(f"unknown motion id {motion_id!r}; the graph has {list(self.ids)}") from None

    def splices(self) -> list[Splice]:
        """All splices in graph.json order: loops (by motion), then transitions."""
        return [s for s in self.loop_splices if s is not None] + list(self.transition_splices)

    def playback_model(self) -> PlaybackModel:
        """The graph's playback model (``playback.py``)."""
        return model_of([m.n_frames for m in self.motions], self.loops, self.transitions, self.params.splice.n)

    # ------------------------------------------------------------------ graph.json
    def to_json(self) -> dict:
        """graph.json as a dict (format "kinegraph.graph/2"; see docs/graph-json.md)."""
        ids = list(self.ids)
        splice_items = []
        motions = []
        model = self.playback_model()
        for i, m in enumerate(self.motions):
            lp = self.loops[i]
            entry: dict[str, Any] = {
                "id": ids[i],
                "name": m.name,
                "frames": m.n_frames,
                "source": m.source,
                "joints": [KINECT_V1_NAMES[k] for k in np.flatnonzero(self.joint_masks[i])],
                "loop": None,
            }
            if lp is not None:
                sp = self.loop_splices[i]
                al = getattr(lp, "alignment", None)
                entry["loop"] = {
                    "start": lp.start,
                    "end": lp.end,
                    "cost": _r(lp.cost),
                    "length": lp.length,
                    "n": self.params.splice.n,
                    "alignment": al.to_json() if al is not None else None,
                    "splice": len(splice_items) if sp is not None else None,
                    "quality": _clean(self.loop_quality[i]),
                }
                if sp is not None:
                    splice_items.append(self._splice_item(sp, "loop", i))
            entry["range"] = [model.lo[i], model.hi[i]]
            if self.analysis:
                entry["analysis"] = _clean(self.analysis[i])
            motions.append(entry)
        transitions = []
        for k, t in enumerate(self.transitions):
            sp = self.transition_splices[k]
            J = int(np.count_nonzero(self.joint_masks[t.source] & self.joint_masks[t.target])) or 1
            transitions.append({
                "from": ids[t.source],
                "to": ids[t.target],
                "from_frame": t.from_frame,
                "to_frame": t.to_frame,
                "cost": _r(t.cost),
                "cost_per_joint": _r(_r(t.cost) / J),  # of the stored cost: the same after a round trip
                "n": t.half_width(self.params.splice.n),
                "synthesized": bool(t.synthesized),
                "bridge": (t.purpose or None) if t.synthesized else None,
                "skip": t.skip,
                "leaves": _where(t.from_frame, self.loops[t.source]),
                "lands": _where(t.to_frame, self.loops[t.target]),
                "alignment": t.alignment.to_json() if t.alignment is not None else None,
                "splice": len(splice_items),
                "quality": _clean(self.transition_quality[k]),
            })
            splice_items.append(self._splice_item(sp, "transition", k))
        return {
            "format": FORMAT,
            "fps": self.params.fps,
            "start": {"motion": ids[model.start[0]], "frame": model.start[1]},
            "motions": motions,
            "transitions": transitions,
            "splices": {"file": SPLICES_FILE, "n": self.params.splice.n, "items": splice_items},
            "quality": _clean(self.quality),
            "health": self.health.to_json(ids),
            "params": params_to_dict(self.params),
            **self._clouds_json(),
        }

    def _clouds_json(self) -> dict:
        """graph.json "clouds": the spliced clouds file, which splices have clouds, repair figures."""
        with_clouds = [k for k, c in enumerate(self.spliced_clouds) if c is not None]
        if self.repair is None and not with_clouds:
            return {}
        return {"clouds": {"file": CLOUDS_FILE if with_clouds else None, "splices": with_clouds,
                           "repair": _clean(self.repair.to_json()) if self.repair is not None else None}}

    def _splice_item(self, sp: Splice, edge: str, index: int) -> dict:
        return {
            "edge": edge,
            "index": index,
            "from_frame": sp.from_frame,
            "to_frame": sp.to_frame,
            "n": int(sp.n),
            "replaces": [[self.ids[int(m)], int(f)] for m, f in sp.replaced],
        }

    # ------------------------------------------------------------------ files
    def save(self, directory: str | os.PathLike) -> Path:
        """Write graph.json, splices.npz and skeletons.npz into ``directory`` (created).

        Each file is written to a temporary name and renamed, graph.json last, so a reader never
        sees a half-written graph.
        """
        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)
        sps = self.splices()
        J = self.motions[0].n_joints if self.motions else 20
        # splices of different half-widths (bridges blend longer): rows of all splices, with offsets
        offsets = np.concatenate(([0], np.cumsum([2 * int(s.n) for s in sps]))).astype(np.int64)
        joints = np.concatenate([s.joints for s in sps]) if sps else np.zeros((0, J, 3), np.float32)
        repl = np.concatenate([s.replaced for s in sps]) if sps else np.zeros((0, 2), np.int64)
        _atomic_npz(d / SPLICES_FILE, joints=joints.astype(np.float32).reshape(-1, J, 3), motion=repl[:, 0].astype(np.int64),
                    frame=repl[:, 1].astype(np.int64), offsets=offsets)
        arrays: dict[str, np.ndarray] = {"joint_masks": self.joint_masks}
        for i, m in enumerate(self.motions):
            arrays[f"joints_{i}"] = m.joints
            arrays[f"valid_{i}"] = m.valid
            arrays[f"conf_{i}"] = m.joint_conf
            arrays[f"timestamps_{i}"] = m.timestamps_us
            arrays[f"candidate_{i}"] = self.candidates[i]
        _atomic_npz(d / SKELETONS_FILE, **arrays)
        clouds = {}
        for k, c in enumerate(self.spliced_clouds):  # splice k's 2n deformed clouds (deform.SplicedClouds)
            if c is not None:
                clouds[f"points_{k}"], clouds[f"offsets_{k}"] = c.points, c.offsets
                if c.colors is not None:
                    clouds[f"colors_{k}"] = c.colors
        if clouds:
            _atomic_npz(d / CLOUDS_FILE, **clouds)
        doc = self.to_json()
        check_graph_json(doc)
        text = json.dumps(doc, indent=1, allow_nan=False)
        _atomic_write(d / GRAPH_FILE, text.encode())
        return d / GRAPH_FILE

    @classmethod
    def load(cls, directory: str | os.PathLike) -> "GraphResult":
        """Read a graph written by ``save``; ``ValueError`` when the files do not fit together."""
        d = Path(directory)
        g = json.loads((d / GRAPH_FILE).read_text())
        check_graph_json(g)
        params = params_from_dict(g["params"])
        with np.load(d / SKELETONS_FILE, allow_pickle=False) as z:
            sk = {k: z[k] for k in z.files}
        with np.load(d / SPLICES_FILE, allow_pickle=False) as z:
            sj, sm, sf = z["joints"], z["motion"], z["frame"]
            if "offsets" in z.files:  # format /2: rows of all splices
                off = z["offsets"].astype(np.int64)
                sj, sm, sf = ([a[off[k] : off[k + 1]] for k in range(len(off) - 1)] for a in (sj, sm, sf))
        ids = tuple(m["id"] for m in g["motions"])
        motions = []
        for i, me in enumerate(g["motions"]):
            motions.append(Motion.from_joints(
                sk[f"joints_{i}"], params.fps, name=me["name"], valid=sk[f"valid_{i}"],
                joint_conf=sk[f"conf_{i}"], timestamps_us=sk[f"timestamps_{i}"], source=me.get("source", ""),
            ))
        items = g["splices"]["items"]

        def splice_at(k: int, source: int, target: int, align: Alignment | None) -> Splice:
            it = items[k]
            rep = np.stack([sm[k], sf[k]], axis=1).astype(np.int64).reshape(-1, 2)
            n = int(it["n"]) if it.get("n") is not None else params.splice.n
            return Splice(source, target, int(it["from_frame"]), int(it["to_frame"]), n, rep, np.asarray(sj[k], np.float32), align)

        loops, lsp, lq, analysis = [], [], [], []
        for i, me in enumerate(g["motions"]):
            lp = me["loop"]
            if lp is None:
                loops.append(None), lsp.append(None), lq.append(None)
            else:
                lal = Alignment.from_json(lp["alignment"]) if lp.get("alignment") else None
                loops.append(Loop.from_frames(lp["start"], lp["end"], lp["cost"], lal))
                lsp.append(splice_at(lp["splice"], i, i, lal) if lp.get("splice") is not None else None)
                lq.append(lp.get("quality"))
            analysis.append(me.get("analysis", {}))
        trs, tsp, tq = [], [], []
        for te in g["transitions"]:
            a, b = ids.index(te["from"]), ids.index(te["to"])
            al = Alignment.from_json(te["alignment"]) if te.get("alignment") else None
            sp = splice_at(te["splice"], a, b, al)
            n = int(te["n"]) if te.get("n") is not None else sp.n
            trs.append(Transition.from_frames(a, b, te["from_frame"], te["to_frame"], te["cost"], alignment=al, n=n,
                                              synthesized=bool(te.get("synthesized", False)),
                                              purpose=str(te.get("bridge") or ("skip" if a == b else ""))))
            tsp.append(sp)
            tq.append(te.get("quality") or {})
        masks = sk["joint_masks"].astype(bool)
        health = _health(list(ids), [m.n_frames for m in motions], loops, trs, params, masks)
        return cls(
            motions=tuple(motions), ids=ids, loops=tuple(loops), transitions=tuple(trs),
            loop_splices=tuple(lsp), transition_splices=tuple(tsp), loop_quality=tuple(lq),
            transition_quality=tuple(tq), quality=g.get("quality", {}), health=health, params=params,
            joint_masks=sk["joint_masks"].astype(bool),
            candidates=tuple(sk[f"candidate_{i}"].astype(bool) for i in range(len(motions))),
            analysis=tuple(analysis), spliced_clouds=_load_clouds(d, g),
        )


# ---------------------------------------------------------------------------- helpers
def _load_clouds(d: Path, g: dict) -> tuple[SplicedClouds | None, ...]:
    """The deformed clouds written by ``save`` (splices()-aligned), or () when there are none."""
    cj = g.get("clouds") or {}
    if not cj.get("file") or not (d / cj["file"]).is_file():
        return ()
    out: list[SplicedClouds | None] = [None] * len(g["splices"]["items"])
    with np.load(d / cj["file"], allow_pickle=False) as z:
        for k in cj.get("splices", []):
            col = z[f"colors_{k}"] if f"colors_{k}" in z.files else None
            out[int(k)] = SplicedClouds(z[f"points_{k}"], z[f"offsets_{k}"].astype(np.int64), col, ())
    return tuple(out)


def _cloud_quality(motions, repair, lsp, tsp, lq, tq, sclouds, spans, params: GraphParams) -> dict | None:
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


def _where(frame: int, lp: Loop | None) -> str:
    """Where an edge leaves or lands: "loop", "before-loop", "after-loop", or "motion" (no loop)."""
    if lp is None:
        return "motion"
    if frame < lp.start:
        return "before-loop"
    return "after-loop" if frame > lp.end else "loop"


def _spans(n_frames: list[int], loops, transitions, params: GraphParams) -> list[tuple[int, int]]:
    """The frames lo..hi a player shows of each motion (``playback.PlaybackModel``)."""
    model = model_of(n_frames, loops, transitions, params.splice.n)
    return list(zip(model.lo, model.hi))


def _joints_used(transitions: Sequence[Transition], masks: np.ndarray) -> list[int]:
    return [int(np.count_nonzero(masks[t.source] & masks[t.target])) for t in transitions]


def _health(ids: list[str], n_frames: list[int], loops, transitions, params: GraphParams, masks: np.ndarray) -> Health:
    model = model_of(n_frames, loops, transitions, params.splice.n)
    return graph_health(ids, model, list(loops), list(transitions), fps=params.fps,
                        threshold_per_joint=params.transitions.max_cost_per_joint, joints_used=_joints_used(transitions, masks))


def _r(x: float, nd: int = 6) -> float | None:
    return None if x is None or not math.isfinite(x) else round(float(x), nd)


def _clean(v: Any) -> Any:
    """JSON-safe copy: NaN/inf -> None, numpy scalars -> Python, tuples -> lists."""
    if isinstance(v, dict):
        return {str(k): _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return _r(float(v))
    return v


def _atomic_write(path: Path, data: bytes) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix="." + path.name, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, 0o644)  # mkstemp makes 0600; results are ordinary readable files
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _atomic_npz(path: Path, **arrays: np.ndarray) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix="." + path.name, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez_compressed(fh, **arrays)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _prepare(motions: Sequence[Motion], fps: float) -> list[Motion]:
    out = []
    for m in motions:
        if not isinstance(m, Motion):
            raise TypeError(f"build_graph wants Motion objects, got {type(m).__name__}; load files with kinegraph.motion.io.load_motions")
        v1 = m.to_kinect_v1()
        if abs(v1.fps - fps) > 1e-6 * fps:
            from kinegraph.motion.resample import resample  # only when a motion needs it

            v1 = resample(v1, fps)
        out.append(v1)
    return out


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


def _loop_splice(m: Motion, i: int, lp: Loop | None, params: GraphParams) -> Splice | None:
    if lp is None:
        return None
    return make_splice(i, m.joints, m.valid, lp.end, i, m.joints, m.valid, lp.start, params.splice.n, params.splice.kind,
                       lp.alignment)


def _transition_splice(motions: list[Motion], t: Transition, params: GraphParams) -> Splice:
    A, B = motions[t.source], motions[t.target]
    return make_splice(t.source, A.joints, A.valid, t.from_frame, t.target, B.joints, B.valid, t.to_frame,
                       t.half_width(params.splice.n), params.splice.kind, t.alignment)


def _edge_quality(motions: list[Motion], sp: Splice | None, ref: float, mask: np.ndarray) -> dict | None:
    if sp is None:
        return None
    before, after = seam_jerk(motions[sp.source].joints, motions[sp.target].joints, sp, ref, mask)
    return {"seam_jerk_before": before, "seam_jerk_after": after}


def _graph_quality(motions, ids, loops, transitions, loop_q, trans_q, health: Health, params: GraphParams, ref: float) -> dict:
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


# ---------------------------------------------------------------------------- build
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
    lsp = [_loop_splice(m, i, loops[i], params) for i, m in enumerate(prepared)]
    tsp = [_transition_splice(prepared, t, params) for t in trans]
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
    lq = [_edge_quality(prepared, s, ref, masks[i]) for i, s in enumerate(lsp)]
    tq = [_edge_quality(prepared, s, ref, masks[t.source] & masks[t.target]) for t, s in zip(trans, tsp)]
    finish("quality", t0)
    # clouds (cloud_metrics.py): fit error of shown frames, shape gap at junctions before/after deformation
    t0 = time.perf_counter()
    spans = _spans([m.n_frames for m in prepared], loops, trans, params)
    cloud_q = _cloud_quality(prepared, repair, lsp, tsp, lq, tq, sclouds, spans, params) if repair is not None else None
    release_all(prepared)
    finish("cloud_quality", t0)

    t0 = time.perf_counter()
    report("health", 0.0)
    health = _health(list(ids_t), [m.n_frames for m in prepared], loops, trans, params, masks)
    quality = _graph_quality(prepared, ids_t, loops, trans, lq, tq, health, params, ref)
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
        repair=repair, spliced_clouds=sclouds,
    )


# ---------------------------------------------------------------------------- hand edits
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
        new_lsp[i] = _loop_splice(m, i, lp, P)
        new_lq[i] = _edge_quality(motions, new_lsp[i], ref, result.joint_masks[i])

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
            sp = _transition_splice(motions, t, P)
            new_t.append(t)
            new_tsp.append(sp)
            new_tq.append(_edge_quality(motions, sp, ref, mask))
    health = _health(list(result.ids), [m.n_frames for m in motions], new_loops, new_t, P, result.joint_masks)
    quality = _graph_quality(motions, result.ids, new_loops, new_t, new_lq, new_tq, health, P, ref)
    new_clouds = _respliced_clouds(result, [x for x in new_lsp if x is not None] + list(new_tsp), cancel)
    if new_clouds:  # cloud figures of the edited graph (edited edges' quality dicts are new ones)
        new_lq = [dict(q) if q is not None else None for q in new_lq]
        new_tq = [dict(q) for q in new_tq]
        cq = _cloud_quality(motions, result.repair, new_lsp, new_tsp, new_lq, new_tq, new_clouds,
                            _spans([m.n_frames for m in motions], new_loops, new_t, P), P)
        if cq is not None:
            quality["clouds"] = cq
    return replace(
        result, loops=tuple(new_loops), transitions=tuple(new_t), loop_splices=tuple(new_lsp),
        transition_splices=tuple(new_tsp), loop_quality=tuple(new_lq), transition_quality=tuple(new_tq),
        quality=quality, health=health, timings={}, spliced_clouds=new_clouds,
    )


def _respliced_clouds(result: GraphResult, splices: list[Splice], cancel: Cancel | None = None) -> tuple[SplicedClouds | None, ...]:
    """Clouds for edited splices: unchanged splices keep theirs, changed ones are deformed anew
    when their motions have clouds (a loaded result has none: None). A graph built without any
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
