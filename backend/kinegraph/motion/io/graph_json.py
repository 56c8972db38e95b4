"""The graph.json contract (DESIGN.md section 3; docs/graph-json.md): writing and checking a document.

``graph_document(result, arrays_file)`` is graph.json of a built graph (``GraphResult.to_json``;
the stored result's files are ``result_store``'s). ``check_graph_json(doc)`` raises ``ValueError``
naming the first field that breaks the contract, so scripts, the server and the viewer-package
encoder can trust what they read. Fields may be added to the format, never renamed.
"""

from __future__ import annotations

import json
import math
import os
from typing import Any

import numpy as np

from kinegraph.motion.joints import KINECT_V1_NAMES
from kinegraph.motion.params import params_to_dict

__all__ = ["FORMAT", "FORMATS", "check_graph_json", "graph_document", "read_graph_json"]

FORMAT = "kinegraph.graph/2"
#: formats read (a /1 document plays by the /2 rules, docs/graph-json.md "Reading /1")
FORMATS = ("kinegraph.graph/1", FORMAT)


def _int(v: Any, where: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise ValueError(f"graph.json: {where} must be a whole number, got {v!r}")
    return v


def _cost(v: Any, where: str) -> None:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
        raise ValueError(f"graph.json: {where} must be a finite non-negative number (metres), got {v!r}")


def check_graph_json(doc: Any) -> None:
    """Raise ``ValueError`` when ``doc`` is not a valid kinegraph.graph/2 (or /1) document."""
    if not isinstance(doc, dict):
        raise ValueError("graph.json must hold a JSON object")
    if doc.get("format") not in FORMATS:
        raise ValueError(f"graph.json: format must be {FORMAT!r} (or the older {FORMATS[0]!r}), got {doc.get('format')!r}")
    fps = doc.get("fps")
    if isinstance(fps, bool) or not isinstance(fps, (int, float)) or not 0 < fps <= 1000:
        raise ValueError(f"graph.json: fps must be a number in (0, 1000], got {fps!r}")
    motions = doc.get("motions")
    if not isinstance(motions, list) or not motions:
        raise ValueError("graph.json: motions must be a non-empty list")
    frames: dict[str, int] = {}
    for i, m in enumerate(motions):
        where = f"motions[{i}]"
        if not isinstance(m, dict) or not isinstance(m.get("id"), str) or not m["id"]:
            raise ValueError(f"graph.json: {where}.id must be a non-empty string")
        if m["id"] in frames:
            raise ValueError(f"graph.json: motion id {m['id']!r} appears twice")
        F = _int(m.get("frames"), f"{where}.frames")
        if F < 1:
            raise ValueError(f"graph.json: {where}.frames must be >= 1")
        frames[m["id"]] = F
        if not isinstance(m.get("name"), str):
            raise ValueError(f"graph.json: {where}.name must be a string")
        lp = m.get("loop", "missing")
        if lp == "missing":
            raise ValueError(f"graph.json: {where}.loop is missing (null when the motion has no loop)")
        if lp is not None:
            s, e = _int(lp.get("start"), f"{where}.loop.start"), _int(lp.get("end"), f"{where}.loop.end")
            if not 0 <= s < e < F:
                raise ValueError(f"graph.json: {where}.loop needs 0 <= start < end < frames ({F}), got {s}..{e}")
            _cost(lp.get("cost"), f"{where}.loop.cost")
            if lp.get("n") is not None and not 0 <= _int(lp["n"], f"{where}.loop.n") <= 30:
                raise ValueError(f"graph.json: {where}.loop.n must be 0..30, got {lp['n']}")
    trans = doc.get("transitions")
    if not isinstance(trans, list):
        raise ValueError("graph.json: transitions must be a list")
    for k, t in enumerate(trans):
        where = f"transitions[{k}]"
        if not isinstance(t, dict):
            raise ValueError(f"graph.json: {where} must be an object")
        for end in ("from", "to"):
            if t.get(end) not in frames:
                raise ValueError(f"graph.json: {where}.{end} = {t.get(end)!r} is not a motion id")
        pf, tf = _int(t.get("from_frame"), f"{where}.from_frame"), _int(t.get("to_frame"), f"{where}.to_frame")
        if not 0 <= pf < frames[t["from"]] or not 0 <= tf < frames[t["to"]]:
            raise ValueError(f"graph.json: {where} frames {pf} -> {tf} lie outside the motions")
        _cost(t.get("cost"), f"{where}.cost")
        if t.get("n") is not None and not 0 <= _int(t["n"], f"{where}.n") <= 150:
            raise ValueError(f"graph.json: {where}.n must be 0..150, got {t['n']}")
        if "synthesized" in t and not isinstance(t["synthesized"], bool):
            raise ValueError(f"graph.json: {where}.synthesized must be true or false, got {t['synthesized']!r}")
    st = doc.get("start")
    if st is not None:
        if not isinstance(st, dict) or st.get("motion") not in frames:
            raise ValueError(f"graph.json: start.motion must be a motion id, got {st!r}")
        f0 = _int(st.get("frame"), "start.frame")
        if not 0 <= f0 < frames[st["motion"]]:
            raise ValueError(f"graph.json: start.frame {f0} lies outside motion {st['motion']!r}")
    if not isinstance(doc.get("params"), dict):
        raise ValueError("graph.json: params must be an object")


def read_graph_json(path: str | os.PathLike) -> dict:
    """Load and check a graph.json file."""
    with open(path, encoding="utf-8") as fh:
        doc = json.load(fh)
    check_graph_json(doc)
    return doc


# ---------------------------------------------------------------------------- writing
def graph_document(result: Any, arrays_file: str) -> dict:
    """graph.json of ``result`` (a ``kinegraph.motion.result.GraphResult``) as a dict, format
    "kinegraph.graph/2"; ``arrays_file`` is the name of the file holding its arrays (the splices'
    rows and the deformed clouds), written beside it."""
    ids = list(result.ids)
    params = result.params
    splice_items: list[dict] = []
    motions = []
    model = result.playback_model()
    for i, m in enumerate(result.motions):
        lp = result.loops[i]
        entry: dict[str, Any] = {
            "id": ids[i],
            "name": m.name,
            "frames": m.n_frames,
            "source": m.source,
            "joints": [KINECT_V1_NAMES[k] for k in np.flatnonzero(result.joint_masks[i])],
            "loop": None,
        }
        if lp is not None:
            sp = result.loop_splices[i]
            al = getattr(lp, "alignment", None)
            entry["loop"] = {
                "start": lp.start,
                "end": lp.end,
                "cost": _r(lp.cost),
                "length": lp.length,
                "n": params.splice.n,
                "alignment": al.to_json() if al is not None else None,
                "splice": len(splice_items) if sp is not None else None,
                "quality": _clean(result.loop_quality[i]),
            }
            if sp is not None:
                splice_items.append(_splice_item(ids, sp, "loop", i))
        entry["range"] = [model.lo[i], model.hi[i]]
        if result.analysis:
            entry["analysis"] = _clean(result.analysis[i])
        motions.append(entry)
    transitions = []
    for k, t in enumerate(result.transitions):
        sp = result.transition_splices[k]
        J = int(np.count_nonzero(result.joint_masks[t.source] & result.joint_masks[t.target])) or 1
        transitions.append({
            "from": ids[t.source],
            "to": ids[t.target],
            "from_frame": t.from_frame,
            "to_frame": t.to_frame,
            "cost": _r(t.cost),
            "cost_per_joint": _r(_r(t.cost) / J),  # of the stored cost: the same after a round trip
            "n": t.half_width(params.splice.n),
            "synthesized": bool(t.synthesized),
            "bridge": (t.purpose or None) if t.synthesized else None,
            "skip": t.skip,
            "leaves": _where(t.from_frame, result.loops[t.source]),
            "lands": _where(t.to_frame, result.loops[t.target]),
            "alignment": t.alignment.to_json() if t.alignment is not None else None,
            "splice": len(splice_items),
            "quality": _clean(result.transition_quality[k]),
        })
        splice_items.append(_splice_item(ids, sp, "transition", k))
    return {
        "format": FORMAT,
        "fps": params.fps,
        "start": {"motion": ids[model.start[0]], "frame": model.start[1]},
        "motions": motions,
        "transitions": transitions,
        "splices": {"file": arrays_file, "n": params.splice.n, "items": splice_items},
        "quality": _clean(result.quality),
        "health": result.health.to_json(ids),
        "params": params_to_dict(params),
        **_clouds_json(result, arrays_file),
    }


def _clouds_json(result: Any, arrays_file: str) -> dict:
    """graph.json "clouds": the file of the deformed clouds, which splices have them, repair figures."""
    with_clouds = [k for k, c in enumerate(result.spliced_clouds) if c is not None]
    if result.repair is None and not with_clouds:
        return {}
    return {"clouds": {"file": arrays_file if with_clouds else None, "splices": with_clouds,
                       "repair": _clean(result.repair.to_json()) if result.repair is not None else None}}


def _splice_item(ids: list[str], sp: Any, edge: str, index: int) -> dict:
    return {
        "edge": edge,
        "index": index,
        "from_frame": sp.from_frame,
        "to_frame": sp.to_frame,
        "n": int(sp.n),
        "replaces": [[ids[int(m)], int(f)] for m, f in sp.replaced],
    }


def _where(frame: int, lp: Any) -> str:
    """Where an edge leaves or lands: "loop", "before-loop", "after-loop", or "motion" (no loop)."""
    if lp is None:
        return "motion"
    if frame < lp.start:
        return "before-loop"
    return "after-loop" if frame > lp.end else "loop"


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
