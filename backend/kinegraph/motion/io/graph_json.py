"""The graph.json contract (DESIGN.md section 3; docs/graph-json.md): checking a document.

``check_graph_json(doc)`` raises ``ValueError`` naming the first field that breaks the contract,
so scripts, the server and the viewer-package encoder can trust what they read. Fields may be
added to the format, never renamed.
"""

from __future__ import annotations

import json
import math
import os
from typing import Any

__all__ = ["FORMAT", "FORMATS", "check_graph_json", "read_graph_json"]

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
