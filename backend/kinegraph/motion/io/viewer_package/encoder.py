"""The viewer-package encoder: which frames and junctions go in, in which order, and the manifest.

A motion contributes the frames the playback model can show (``shown_frames``); blocks come in
loading order (the start motion's loop first, then breadth-first along transitions,
``motion_order``), each junction's spliced frames in their own block. ``blocks`` lays out each
block; the manifest lists them with the motions, transitions, splices and switch latencies.

The blocks are laid out first (which frames, in loading order), then packed on ``workers``
threads (the numba kernels release the GIL), a few blocks in flight at once so only their
clouds' pages are resident, and added in loading order: the same bytes as packing them one at a
time (``workers=1``).
"""

from __future__ import annotations

import json
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import partial
from typing import Any, Callable, Iterable, Iterator, Mapping, Sequence

import numpy as np

from kinegraph.motion.clouds.streamed import release
from kinegraph.motion.graph.playback import model_from_graph_json
from kinegraph.motion.io.viewer_package.blocks import pack_frames
from kinegraph.motion.io.viewer_package.format import FORMAT, MANIFEST, PackageParams
from kinegraph.motion.joints import KINECT_V1_BONES
from kinegraph.motion.types import Motion


@dataclass(frozen=True, eq=False)
class SpliceFrames:
    """The 2n frames the player shows in place of captured frames at one junction.

    Attributes
    ----------
    edge : {"loop", "transition"}
        A motion's loop junction (loop.end -> loop.start) or a transition.
    index : int
        Motion index (loop) or transition index in graph.json.
    replaced : ndarray of shape (2n, 2), int64
        (motion index, frame) of the captured frame each spliced frame replaces, in shown order:
        A[from_frame-n+1 .. from_frame], B[to_frame .. to_frame+n-1].
    joints : ndarray of shape (2n, J, 3), float32
        Spliced skeletons, each in the coordinates of the motion whose frame it replaces.
    points : ndarray of shape (P, 3), float32, optional
        Deformed clouds of the 2n frames concatenated; None: the player shows the replaced
        frames' own clouds with the spliced skeleton.
    point_offsets : ndarray of shape (2n + 1,), int64, optional
    colors : ndarray of shape (P, 3), uint8, optional
    """

    edge: str
    index: int
    replaced: np.ndarray
    joints: np.ndarray
    points: np.ndarray | None = None
    point_offsets: np.ndarray | None = None
    colors: np.ndarray | None = None

    @property
    def n(self) -> int:
        return int(self.joints.shape[0]) // 2


# ---------------------------------------------------------------------------------- playback
def shown_frames(graph: Mapping[str, Any], splices: Sequence[SpliceFrames] = ()) -> dict[str, np.ndarray]:
    """Frames of each motion the player can show.

    Parameters
    ----------
    graph : dict
        graph.json (format /2, or /1 read as /2): ``motions``, ``transitions``, ``start``.
    splices : sequence of SpliceFrames
        The junctions' spliced frames; for a splice without deformed clouds the frames it
        replaces are kept too (the player shows their clouds under the spliced skeleton).

    Returns
    -------
    dict of str to ndarray of int
        Motion id -> sorted unique frame numbers: the playback model's range lo..hi of each
        motion (docs/graph-json.md "Shown range"), plus those replaced frames.
    """
    gm = list(graph["motions"])
    ids = [m["id"] for m in gm]
    model = model_from_graph_json(graph)
    shown: dict[str, set[int]] = {mid: set(range(model.lo[i], model.hi[i] + 1)) for i, mid in enumerate(ids)}
    for sp in splices:
        if sp.points is None:
            for mi, f in np.asarray(sp.replaced).tolist():
                if 0 <= f < int(gm[mi]["frames"]):
                    shown[ids[mi]].add(int(f))
    return {mid: np.array(sorted(v), dtype=np.int64) for mid, v in shown.items()}


def _runs(frames: np.ndarray, limit: int) -> list[tuple[int, int]]:
    """Split sorted frame numbers into contiguous runs (first, count) of at most ``limit``."""
    runs: list[tuple[int, int]] = []
    if len(frames) == 0:
        return runs
    breaks = np.flatnonzero(np.diff(frames) != 1) + 1
    for part in np.split(frames, breaks):
        for k in range(0, len(part), limit):
            chunk = part[k : k + limit]
            runs.append((int(chunk[0]), len(chunk)))
    return runs


def motion_order(graph: Mapping[str, Any]) -> list[str]:
    """Motion ids in breadth-first order from the start motion along transitions (the loading order).

    Motions not reachable from the start come last, in graph order.
    """
    ids = [m["id"] for m in graph["motions"]]
    if not ids:
        return []
    model = model_from_graph_json(graph)
    first = ids[model.start[0]]
    out_edges: dict[str, list[str]] = {i: [] for i in ids}
    for t in graph.get("transitions", []):
        out_edges[t["from"]].append(t["to"])
    seen, order, queue = {first}, [], deque([first])
    while queue:
        m = queue.popleft()
        order.append(m)
        for nxt in out_edges[m]:
            if nxt not in seen:
                seen.add(nxt)
                queue.append(nxt)
    return order + [i for i in ids if i not in seen]


# ---------------------------------------------------------------------------------- switch latency
def graph_latency(graph: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The core's switch-latency figures (``kinegraph.motion.graph.playback``) of a graph.json.

    For graphs that did not come from ``build_graph`` (hand-made, edited); a GraphResult
    carries the same list in ``quality["latency"]``.
    """
    gm = list(graph["motions"])
    ids = [m["id"] for m in gm]
    lat = model_from_graph_json(graph).latency(float(graph["fps"]))
    return [{"from": ids[a], "to": ids[b], **{k: ([ids[x] for x in v] if k == "via" else v) for k, v in d.items()}}
            for (a, b), d in sorted(lat.items())]


# ---------------------------------------------------------------------------------- inputs
def splices_of(result: Any) -> list[SpliceFrames]:
    """The spliced frames of a GraphResult: its loop splices, then its transition splices.

    Deformed clouds come from ``result.spliced_clouds`` (one ``deform.SplicedClouds`` or None
    per splice, in ``result.splices()`` order); a splice without them shows its replaced frames'
    own clouds.
    """
    edges = [("loop", i, sp) for i, sp in enumerate(result.loop_splices) if sp is not None]
    edges += [("transition", k, sp) for k, sp in enumerate(result.transition_splices)]
    clouds = list(getattr(result, "spliced_clouds", None) or ())
    out = []
    for k, (edge, index, sp) in enumerate(edges):
        if int(sp.n) == 0:
            continue
        c = clouds[k] if k < len(clouds) else None
        out.append(SpliceFrames(
            edge, index, np.asarray(sp.replaced, np.int64), np.asarray(sp.joints, np.float32),
            c.points if c is not None else None, c.offsets if c is not None else None, c.colors if c is not None else None,
        ))
    return out


# ---------------------------------------------------------------------------------- packing
#: threads that pack blocks (the tablet's package is built on a 2-core machine)
WORKERS = 2


def _in_order(jobs: Iterable[Callable[[], Any]], workers: int) -> Iterator[Any]:
    """Each job's result, in the jobs' order; run on ``workers`` threads with at most
    ``2 * workers`` jobs submitted and not yet handed back (their inputs are what is resident)."""
    if workers <= 1:
        for job in jobs:
            yield job()
        return
    pool = ThreadPoolExecutor(workers, thread_name_prefix="viewer-package")
    pending: deque = deque()
    try:
        for job in jobs:
            pending.append(pool.submit(job))
            if len(pending) >= 2 * workers:
                yield pending.popleft().result()
        while pending:
            yield pending.popleft().result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _pack_motion(mo: Motion, first: int, count: int, params: PackageParams) -> tuple[bytes, dict[str, Any], list[float]]:
    """The block of frames first .. first+count-1 of a motion; its mapped cloud's pages go back after.

    Another thread may be reading the same motion's next block: ``release`` drops the mapping's
    resident pages, which a reader pages in again from the file (the map is read-only), so it
    only costs that re-read."""
    sel = range(first, first + count)
    clouds = [mo.cloud(f) for f in sel] if mo.has_cloud else None
    cols = [mo.cloud_colors(f) for f in sel] if mo.colors is not None else None
    out = pack_frames(mo.joints[first : first + count], clouds, cols, params)
    release(mo)  # a mapped cloud (motion.streamed): the block's pages go back once it is packed
    return out


# ---------------------------------------------------------------------------------- encoder
def encode_package(result: Any, *, names: Mapping[str, str] | Sequence[str] | None = None, params: PackageParams = PackageParams(),
                   workers: int | None = None) -> dict[str, bytes]:
    """Encode a built motion graph as a viewer package.

    Parameters
    ----------
    result : GraphResult
        The pipeline's result (``kinegraph.motion.pipeline.build_graph``): its prepared
        ``motions`` (with their clouds), ``to_json()`` (graph.json with ``quality.latency``),
        ``loop_splices`` and ``transition_splices``.
    names : dict of str to str, or sequence of str, optional
        Display names of the motions (by id, or in graph order), e.g. the editor's names.
    params : PackageParams
    workers : int, optional
        Threads that pack the blocks (default ``WORKERS``); the bytes do not depend on it.

    Returns
    -------
    dict of str to bytes
        ``"manifest.json"`` and the block files it lists, in loading order.
    """
    graph = result.to_json()
    latency = (graph.get("quality") or {}).get("latency")
    return encode_graph(list(result.motions), graph, splices_of(result), latency=latency, names=names, params=params, workers=workers)


def encode_graph(
    motions: Sequence[Motion],
    graph: Mapping[str, Any],
    splices: Sequence[SpliceFrames] = (),
    *,
    latency: list[dict[str, Any]] | None = None,
    names: Mapping[str, str] | Sequence[str] | None = None,
    params: PackageParams = PackageParams(),
    workers: int | None = None,
) -> dict[str, bytes]:
    """Encode motions + graph.json + spliced frames (the parts of a GraphResult) as a viewer package.

    ``motions[i]`` belongs to ``graph["motions"][i]``. Inputs are not changed. ``latency`` is the
    core's per-pair switch-latency list (graph.json ``quality.latency``); when None it is
    computed with the core's function (``graph_latency``). See ``encode_package`` for the rest.
    """
    workers = WORKERS if workers is None else int(workers)
    if workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    if not isinstance(params, PackageParams):
        raise TypeError(f"params must be a PackageParams, got {type(params).__name__}")
    gm = list(graph.get("motions", []))
    if len(gm) != len(motions):
        raise ValueError(f"graph has {len(gm)} motions but {len(motions)} Motion objects were given; pass them in graph order")
    if not gm:
        raise ValueError("the graph has no motions: build it from at least one motion")
    for m, mo in zip(gm, motions):
        if int(m["frames"]) != mo.n_frames:
            raise ValueError(f"motion {m['id']!r}: graph says {m['frames']} frames, the Motion has {mo.n_frames}")
    transitions = list(graph.get("transitions", []))
    ids = [m["id"] for m in gm]
    for t in transitions:
        if t["from"] not in ids or t["to"] not in ids:
            raise ValueError(f"transition {t} names a motion that is not in the graph")
    if isinstance(names, Mapping):
        label = {i: str(names.get(i, m.get("name", i))) for i, m in zip(ids, gm)}
    elif names is not None:
        names = list(names)
        if len(names) != len(ids):
            raise ValueError(f"{len(names)} names for {len(ids)} motions; give one per motion in graph order")
        label = dict(zip(ids, map(str, names)))
    else:
        label = {i: str(m.get("name", i)) for i, m in zip(ids, gm)}
    splices = list(splices)
    by_edge: dict[tuple[str, int], int] = {}
    for k, sp in enumerate(splices):
        limit = len(gm) if sp.edge == "loop" else len(transitions)
        if sp.edge not in ("loop", "transition") or not 0 <= sp.index < limit:
            raise ValueError(f"splice {k} is for {sp.edge} {sp.index}, but the graph has {len(gm)} motions and {len(transitions)} transitions")
        if sp.joints.ndim != 3 or sp.joints.shape[0] % 2 or sp.joints.shape[0] == 0:
            raise ValueError(f"splice {k}: joints must have shape (2n, J, 3), got {sp.joints.shape}")
        if np.asarray(sp.replaced).shape != (sp.joints.shape[0], 2):
            raise ValueError(f"splice {k}: replaced must have shape {(sp.joints.shape[0], 2)}, got {np.asarray(sp.replaced).shape}")
        if sp.edge == "loop" and not gm[sp.index].get("loop"):
            raise ValueError(f"splice {k} is for the loop of motion {ids[sp.index]!r}, which has no loop")
        by_edge[(sp.edge, sp.index)] = k
    # each edge's half-width: graph.json /2 says it; for a graph that does not, its splice does
    half = {key: splices[k].n for key, k in by_edge.items()}
    gm = [dict(m, loop=dict(m["loop"], n=m["loop"].get("n", half.get(("loop", i), 0)))) if m.get("loop") else m for i, m in enumerate(gm)]
    transitions = [dict(t, n=t.get("n", half.get(("transition", i), 0))) for i, t in enumerate(transitions)]
    for key, k in by_edge.items():
        stated = gm[key[1]]["loop"]["n"] if key[0] == "loop" else transitions[key[1]]["n"]
        if int(stated) != splices[k].n:
            raise ValueError(f"splice {k} of {key[0]} {key[1]} has n = {splices[k].n}, but the graph says n = {stated}")
    playback = {"fps": graph["fps"], "motions": gm, "transitions": transitions, "start": graph.get("start")}
    model = model_from_graph_json(playback)
    shown = shown_frames(playback, splices)
    by_id = dict(zip(ids, motions))
    index_of = {mid: k for k, mid in enumerate(ids)}

    files: dict[str, bytes] = {}
    blocks: list[dict[str, Any]] = []
    errors: list[float] = []
    splice_block: dict[int, int] = {}
    plan: list[tuple[dict[str, Any], Callable[[], tuple[bytes, dict[str, Any], list[float]]]]] = []  # (holds, pack), loading order

    def add_block(holds: dict[str, Any], data: bytes, table: dict[str, Any], errs: list[float]) -> None:
        name = f"b{len(blocks):03d}.bin"
        files[name] = data
        blocks.append({"file": name, "bytes": len(data), "holds": holds, **table})
        errors.extend(errs)

    def motion_blocks(mid: str, frames: np.ndarray, role: str) -> None:
        mo = by_id[mid]
        runs = _runs(frames, params.frames_per_block)
        if not plan and runs and runs[0][1] > params.first_block_frames:  # a small first block
            f0, c0 = runs[0]
            k = params.first_block_frames
            runs[0:1] = [(f0, k), (f0 + k, c0 - k)]
        for first, count in runs:
            plan.append(({"kind": "motion", "motion": mid, "first": first, "count": count, "role": role},
                         partial(_pack_motion, mo, first, count, params)))

    def add_splice(k: int) -> None:
        if k in splice_block:
            return
        sp = splices[k]
        c = sp.joints.shape[0]
        clouds = cols = None
        if sp.points is not None:
            off = np.asarray(sp.point_offsets)
            if off.shape != (c + 1,):
                raise ValueError(f"splice {k}: point_offsets must have shape {(c + 1,)}, got {off.shape}")
            clouds = [sp.points[off[j] : off[j + 1]] for j in range(c)]
            if sp.colors is not None:
                cols = [sp.colors[off[j] : off[j + 1]] for j in range(c)]
        splice_block[k] = len(plan)
        plan.append(({"kind": "splice", "splice": k, "count": c}, partial(pack_frames, np.asarray(sp.joints, np.float32), clouds, cols, params)))

    # Loading order: the start motion's loop first, then its loop splice; then, motion by motion in
    # breadth-first order, the splices of the transitions into it, its frames, its loop splice.
    # Splices into the start motion come last.
    order = motion_order(playback)
    for mid in order:
        mi = index_of[mid]
        lp = gm[mi].get("loop")
        s, e = (int(lp["start"]), int(lp["end"])) if lp else (model.lo[mi], model.hi[mi])
        if mid != order[0]:
            for i, t in enumerate(transitions):
                if t["to"] == mid and ("transition", i) in by_edge:
                    add_splice(by_edge[("transition", i)])
        extra = shown[mid][(shown[mid] < s) | (shown[mid] > e)]
        loop = shown[mid][(shown[mid] >= s) & (shown[mid] <= e)]
        if len(extra) and mid != order[0]:
            motion_blocks(mid, extra, "approach")
        motion_blocks(mid, loop, "loop")
        if len(extra) and mid == order[0]:
            motion_blocks(mid, extra, "approach")
        if ("loop", mi) in by_edge:
            add_splice(by_edge[("loop", mi)])
    for k in range(len(splices)):
        add_splice(k)
    for k, (data, table, errs) in enumerate(_in_order([pack for _, pack in plan], workers)):
        add_block(plan[k][0], data, table, errs)

    if latency is None:
        latency = graph_latency(playback)
    bits = params.position_bits
    exit_of = []
    for sp in splices:
        last_m, last_f = (int(v) for v in np.asarray(sp.replaced)[-1])
        exit_of.append([ids[last_m], last_f + 1])
    manifest = {
        "format": FORMAT,
        "fps": float(graph["fps"]),
        "start": {"motion": ids[model.start[0]], "frame": model.start[1]},
        "joint_names": list(motions[0].joint_names),
        "bones": [list(b) for b in KINECT_V1_BONES] if motions[0].joint_set == "kinect_v1" else [],
        "quantisation": {
            "scheme": "per-frame bounding box",
            "position_bits": bits,
            "decode": "x = box_min + q / (2**bits - 1) * box_extent",
            "coding": "morton-varint" if (bits == 8 and params.morton_varint) else "raw",
            "max_error_m": max(errors) if errors else 0.0,
            "colors": "palette8" if params.color_palette else "rgb8",
            "color_max_error": max((b.get("color_error", 0) for b in blocks), default=0),
        },
        "motions": [
            {
                "id": mid,
                "name": label[mid],
                "frames": int(m["frames"]),
                "loop": ({"start": int(m["loop"]["start"]), "end": int(m["loop"]["end"]), "n": model.loops[k].n,
                          "alignment": m["loop"].get("alignment"), "splice": by_edge.get(("loop", k))} if m.get("loop") else None),
                "range": [model.lo[k], model.hi[k]],
                "shown": [[f, f + c - 1] for f, c in _runs(shown[mid], 1 << 30)],
                "has_cloud": by_id[mid].has_cloud,
                "has_colors": bool(by_id[mid].colors is not None and params.include_colors),
            }
            for k, (mid, m) in enumerate(zip(ids, gm))
        ],
        "transitions": [
            {
                "from": t["from"],
                "to": t["to"],
                "from_frame": int(t["from_frame"]),
                "to_frame": int(t["to_frame"]),
                "cost": float(t.get("cost") or 0.0),
                "n": model.trans[i].n,
                "synthesized": bool(t.get("synthesized", False)),
                "splice": by_edge.get(("transition", i)),
                "alignment": t.get("alignment"),
            }
            for i, t in enumerate(transitions)
        ],
        "splices": [
            {
                "edge": sp.edge,
                "index": sp.index,
                "n": sp.n,
                "replaced": [[ids[int(a)], int(f)] for a, f in np.asarray(sp.replaced).tolist()],
                "exit": exit_of[k],
                "has_cloud": sp.points is not None,
                "block": splice_block[k],
            }
            for k, sp in enumerate(splices)
        ],
        "switch_latency": latency,
        "blocks": blocks,
        "total_bytes": int(sum(len(v) for v in files.values())),
    }
    out = {MANIFEST: json.dumps(manifest, separators=(",", ":"), allow_nan=False).encode()}
    out.update(files)
    return out
