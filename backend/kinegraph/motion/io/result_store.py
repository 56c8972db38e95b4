"""A built graph's stored result: the files ``GraphResult.save`` writes and ``GraphResult.load``
reads, and the atomic writers. The only code that knows the result folder's layout; the server's
version folders, the command line's ``build --out`` and the heat maps all go through it.

A result folder holds two files (docs/graph-json.md):

=============  ===================================================================================
``graph.json``  the document (``graph_json.graph_document``), written last, atomically
``graph.npz``   every array of the result: the prepared skeletons and candidates, the spliced
                frames, the deformed clouds of the spliced frames with their deformation
                reports, the repair's per-frame figures and, for a resampled motion, the captured frame each of its frames shows (so the
                captured clouds can be put back frame by frame, ``GraphResult.with_captured_clouds``)
=============  ===================================================================================

Folders of the earlier layout (``splices.npz``, ``skeletons.npz`` and ``spliced_clouds.npz`` beside
graph.json: every folder written before issue 11) are read as they are: graph.json's
``splices.file`` names the arrays file, so each folder says which layout it has. Saving into such a
folder removes the old files once the new graph.json is in place.
"""

from __future__ import annotations

import dataclasses
import json
import os
import tempfile
from pathlib import Path
from typing import Any, BinaryIO, Callable, Sequence

import numpy as np

from kinegraph.motion.clouds.deform import DeformReport
from kinegraph.motion.clouds.deform_splices import SplicedClouds
from kinegraph.motion.clouds.fitting import MotionRepair, RepairReport
from kinegraph.motion.graph.align import Alignment
from kinegraph.motion.graph.loops import Loop
from kinegraph.motion.graph.splice import Splice
from kinegraph.motion.graph.transitions import Transition
from kinegraph.motion.io.graph_json import check_graph_json, graph_document
from kinegraph.motion.params import params_from_dict
from kinegraph.motion.types import Motion

__all__ = ["GRAPH_FILE", "ARRAYS_FILE", "result_document", "save_result", "read_result", "read_skeletons",
           "write_atomic", "write_npz_atomic"]

GRAPH_FILE = "graph.json"
ARRAYS_FILE = "graph.npz"
# the earlier layout (read only)
OLD_SPLICES_FILE, OLD_SKELETONS_FILE, OLD_CLOUDS_FILE = "splices.npz", "skeletons.npz", "spliced_clouds.npz"

_REPAIR = ("fit_before", "fit_after", "replaced", "excluded", "exemplar", "threshold")
#: a deformed frame's report (``DeformReport``): its numbers in one row, its ``stop`` apart
_DEFORM = tuple(f.name for f in dataclasses.fields(DeformReport) if f.name != "stop")


def result_document(result: Any) -> dict:
    """graph.json of ``result`` as stored (its arrays in ``ARRAYS_FILE``)."""
    return graph_document(result, ARRAYS_FILE)


# ---------------------------------------------------------------------------- writing
def save_result(result: Any, directory: str | os.PathLike, *, compact: bool = False) -> Path:
    """Write ``result`` (a ``GraphResult``) into ``directory`` (created): ``graph.npz``, then
    ``graph.json`` (indented, or without spaces when ``compact``). Each file is written to a
    temporary name and renamed, graph.json last, so a reader never sees a half-written graph.
    Files of the earlier layout left in ``directory`` by an older build are removed once the new
    graph.json is in place (it no longer names them). Returns graph.json's path."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    doc = result_document(result)
    check_graph_json(doc)
    write_npz_atomic(d / ARRAYS_FILE, **_arrays(result))
    text = json.dumps(doc, allow_nan=False, **({"separators": (",", ":")} if compact else {"indent": 1}))
    write_atomic(d / GRAPH_FILE, text.encode())
    for name in (OLD_SPLICES_FILE, OLD_SKELETONS_FILE, OLD_CLOUDS_FILE):
        (d / name).unlink(missing_ok=True)
    return d / GRAPH_FILE


def _arrays(result: Any) -> dict[str, np.ndarray]:
    sps = result.splices()
    J = result.motions[0].n_joints if result.motions else 20
    # splices of different half-widths (bridges blend longer): rows of all splices, with offsets
    offsets = np.concatenate(([0], np.cumsum([2 * int(s.n) for s in sps]))).astype(np.int64)
    joints = np.concatenate([s.joints for s in sps]) if sps else np.zeros((0, J, 3), np.float32)
    repl = np.concatenate([s.replaced for s in sps]) if sps else np.zeros((0, 2), np.int64)
    out: dict[str, np.ndarray] = {
        "splice_joints": joints.astype(np.float32).reshape(-1, J, 3), "splice_motion": repl[:, 0].astype(np.int64),
        "splice_frame": repl[:, 1].astype(np.int64), "splice_offsets": offsets, "joint_masks": result.joint_masks,
    }
    for i, m in enumerate(result.motions):
        out[f"joints_{i}"] = m.joints
        out[f"valid_{i}"] = m.valid
        out[f"conf_{i}"] = m.joint_conf
        out[f"timestamps_{i}"] = m.timestamps_us
        out[f"candidate_{i}"] = result.candidates[i]
        src = result.source_frames[i] if result.source_frames else None
        if src is not None:
            out[f"source_frames_{i}"] = np.asarray(src, np.int64)
    for k, c in enumerate(result.spliced_clouds):  # splice k's deformed clouds (deform_splices.SplicedClouds)
        if c is not None:
            out[f"cloud_points_{k}"], out[f"cloud_offsets_{k}"] = c.points, c.offsets
            if c.colors is not None:
                out[f"cloud_colors_{k}"] = c.colors
            out[f"cloud_reports_{k}"], out[f"cloud_stops_{k}"] = _deform_reports(c.reports)
    for i, r in enumerate(result.repair.motions if result.repair is not None else ()):
        if r is not None:
            for name in _REPAIR:
                out[f"repair_{name}_{i}"] = np.asarray(getattr(r, name))
            if r.interpolated is not None:
                out[f"repair_interpolated_{i}"] = r.interpolated
    return out


def _deform_reports(reports: Sequence[DeformReport | None]) -> tuple[np.ndarray, np.ndarray]:
    """(2n, len(_DEFORM)) float64 (NaN rows where a frame was not deformed) and (2n,) stops ("" there)."""
    values = np.full((len(reports), len(_DEFORM)), np.nan)
    stops = np.array([r.stop if r is not None else "" for r in reports], dtype=str)
    for j, r in enumerate(reports):
        if r is not None:
            values[j] = [float(getattr(r, name)) for name in _DEFORM]
    return values, stops


def write_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file renamed over it (readable by all)."""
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


def write_npz_atomic(path: Path, **arrays: np.ndarray) -> None:
    """``np.savez_compressed`` to ``path`` through a temporary file renamed over it."""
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


# ---------------------------------------------------------------------------- reading
def _layout(g: dict) -> str:
    """"one" (graph.npz) or "old" (splices.npz, skeletons.npz, spliced_clouds.npz)."""
    return "one" if (g.get("splices") or {}).get("file") == ARRAYS_FILE else "old"


def read_result(directory: str | os.PathLike) -> dict[str, Any]:
    """The fields of the ``GraphResult`` stored in ``directory``, all but ``health`` (which the
    result type recomputes). ``ValueError`` when the files do not fit together."""
    d = Path(directory)
    g = json.loads((d / GRAPH_FILE).read_text())
    check_graph_json(g)
    params = params_from_dict(g["params"])
    if _layout(g) == "one":
        with np.load(d / ARRAYS_FILE, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        sk = arrays
        sj, sm, sf, off = (arrays[f"splice_{k}"] for k in ("joints", "motion", "frame", "offsets"))
    else:
        arrays = {}
        with np.load(d / OLD_SKELETONS_FILE, allow_pickle=False) as z:
            sk = {k: z[k] for k in z.files}
        with np.load(d / OLD_SPLICES_FILE, allow_pickle=False) as z:
            sj, sm, sf = z["joints"], z["motion"], z["frame"]
            off = z["offsets"] if "offsets" in z.files else None  # format /1: (S, 2n, ...) without offsets
    if off is not None:  # rows of all splices
        off = off.astype(np.int64)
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
    clouds = _clouds(arrays, g) if _layout(g) == "one" else _old_clouds(d, g)
    return dict(
        motions=tuple(motions), ids=ids, loops=tuple(loops), transitions=tuple(trs),
        loop_splices=tuple(lsp), transition_splices=tuple(tsp), loop_quality=tuple(lq),
        transition_quality=tuple(tq), quality=g.get("quality", {}), params=params,
        joint_masks=sk["joint_masks"].astype(bool),
        candidates=tuple(sk[f"candidate_{i}"].astype(bool) for i in range(len(motions))),
        analysis=tuple(analysis), spliced_clouds=clouds, repair=_repair(arrays, g, params),
        source_frames=tuple(arrays.get(f"source_frames_{i}") for i in range(len(motions))) if arrays else (),
    )


def _clouds(arrays: dict[str, np.ndarray], g: dict) -> tuple[SplicedClouds | None, ...]:
    """The deformed clouds of graph.npz (splices()-aligned), or () when there are none."""
    cj = g.get("clouds") or {}
    if not cj.get("file"):
        return ()
    out: list[SplicedClouds | None] = [None] * len(g["splices"]["items"])
    for k in cj.get("splices", []):
        reports: list[DeformReport | None] = []
        for row, stop in zip(arrays[f"cloud_reports_{k}"], arrays[f"cloud_stops_{k}"]):
            v = dict(zip(_DEFORM, row.tolist()))
            reports.append(None if not str(stop) else DeformReport(
                **{name: (int(x) if name in ("n_nodes", "iterations") else x) for name, x in v.items()}, stop=str(stop)))
        out[int(k)] = SplicedClouds(arrays[f"cloud_points_{k}"], arrays[f"cloud_offsets_{k}"].astype(np.int64),
                                    arrays.get(f"cloud_colors_{k}"), tuple(reports))
    return tuple(out)


def _old_clouds(d: Path, g: dict) -> tuple[SplicedClouds | None, ...]:
    """The deformed clouds of an earlier folder's spliced_clouds.npz, or () when there are none."""
    cj = g.get("clouds") or {}
    if not cj.get("file") or not (d / cj["file"]).is_file():
        return ()
    out: list[SplicedClouds | None] = [None] * len(g["splices"]["items"])
    with np.load(d / cj["file"], allow_pickle=False) as z:
        for k in cj.get("splices", []):
            col = z[f"colors_{k}"] if f"colors_{k}" in z.files else None
            out[int(k)] = SplicedClouds(z[f"points_{k}"], z[f"offsets_{k}"].astype(np.int64), col, ())
    return tuple(out)


def _repair(arrays: dict[str, np.ndarray], g: dict, params: Any) -> RepairReport | None:
    """The repair report of graph.npz (None when the graph had no clouds or the folder is of the
    earlier layout, which kept only its summary in graph.json)."""
    rj = (g.get("clouds") or {}).get("repair")
    if rj is None or not arrays:
        return None
    motions: list[MotionRepair | None] = []
    for i, mj in enumerate(rj.get("motions") or []):
        if mj is None or f"repair_fit_before_{i}" not in arrays:
            motions.append(None)
            continue
        a = {name: arrays[f"repair_{name}_{i}"] for name in _REPAIR}
        thr = a["threshold"] if a["threshold"].ndim else float(a["threshold"])
        motions.append(MotionRepair(str(mj.get("name", "")), a["fit_before"], a["fit_after"], a["replaced"].astype(bool),
                                    a["excluded"].astype(bool), a["exemplar"].astype(np.int64), thr,
                                    arrays.get(f"repair_interpolated_{i}")))
    return RepairReport(params.repair, motions)


def read_skeletons(graph: dict, open_file: Callable[[str], BinaryIO], motions: Sequence[int]
                   ) -> tuple[list[tuple[np.ndarray, np.ndarray]], np.ndarray]:
    """The prepared skeletons of some motions of a stored result, without reading the rest.

    ``graph`` is the result's graph.json; ``open_file(name)`` opens a file of the result folder
    (a seekable binary file; ``KeyError`` when it is missing, which this passes on). Returns
    ``(joints (F, 20, 3), valid (F,) bool)`` per motion asked for, and the joint masks (M, 20).
    """
    with open_file(ARRAYS_FILE if _layout(graph) == "one" else OLD_SKELETONS_FILE) as fh:
        with np.load(fh, allow_pickle=False) as z:
            out = [(z[f"joints_{i}"], z[f"valid_{i}"].astype(bool)) for i in motions]
            return out, z["joint_masks"].astype(bool)
