"""The viewer package: what the tablet downloads to play a published motion graph.

A package is a ``manifest.json`` and a few binary blocks (``b000.bin`` ...), see
``backend/docs/viewer-package.md``. It holds only the frames the player can show — each motion's
range lo..hi of the playback model (``kinegraph.motion.graph.playback``: the loop, the frames a
transition lands on before it, those a player plays through after it toward an exit) — and the
spliced frames of each junction. Cloud positions are quantised to 8 (or 16) bit integers inside
each frame's bounding box, so the GPU dequantises them with one pair of uniforms per frame.

This module is pure: numpy in, bytes out. It imports no web, database or job code.

Symbols: F frames of a motion, J joints, P points, n splice half-width, b position bits.
"""

from __future__ import annotations

import json
from collections import deque
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

import numba
import numpy as np

from kinegraph.motion.joints import KINECT_V1_BONES
from kinegraph.motion.graph.playback import model_from_graph_json
from kinegraph.motion.clouds.streamed import release
from kinegraph.motion.types import Motion

FORMAT = "kinegraph.viewer/2"
#: formats the decoder reads (the blocks are the same; /1 manifests predate the /2 playback model)
FORMATS = ("kinegraph.viewer/1", FORMAT)
MANIFEST = "manifest.json"
_ALIGN = 4


@dataclass(frozen=True)
class PackageParams:
    """Knobs of the viewer-package encoder."""

    position_bits: int = 8  # bits per quantised coordinate (8 or 16); 8 keeps paper-4 under 25 MB
    morton_varint: bool = True  # 8-bit only: store each frame's points sorted by Morton code as varint gaps (about 2 bytes a point instead of 3)
    frames_per_block: int = 30  # frames per binary block, so the first frame arrives early
    first_block_frames: int = 8  # frames in the package's very first block (the first frame shows once it is in)
    include_colors: bool = True  # keep per-point colours when the capture has them
    color_palette: bool = True  # colours as a per-block palette (at most 256) and one index byte a point: exact up to 256 colours, else clustered
    max_points_per_frame: int = 65_536  # frames with more points are thinned evenly to this

    def __post_init__(self) -> None:
        if self.position_bits not in (8, 16):
            raise ValueError(f"position_bits must be 8 or 16, got {self.position_bits}")
        if self.frames_per_block < 1 or self.first_block_frames < 1:
            raise ValueError(f"frames_per_block and first_block_frames must be at least 1, got {self.frames_per_block}, {self.first_block_frames}")
        if self.max_points_per_frame < 1:
            raise ValueError(f"max_points_per_frame must be at least 1, got {self.max_points_per_frame}")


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


# ---------------------------------------------------------------------------------- quantisation
def quantise_frame(points: np.ndarray, bits: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quantise one frame's points inside their bounding box.

    Parameters
    ----------
    points : ndarray of shape (Pf, 3), float32
    bits : int
        8 or 16.

    Returns
    -------
    q : ndarray of shape (Pf, 3), uint8 or uint16
    lo : ndarray of shape (3,), float32
        Box minimum.
    extent : ndarray of shape (3,), float32
        Box size; a point decodes as ``lo + q / (2**bits - 1) * extent``.
    """
    top = (1 << bits) - 1
    dtype = np.uint8 if bits == 8 else np.uint16
    if len(points) == 0:
        return np.zeros((0, 3), dtype), np.zeros(3, np.float32), np.zeros(3, np.float32)
    pts = points.astype(np.float64)
    lo = pts.min(axis=0).astype(np.float32)
    extent = (pts.max(axis=0) - lo).astype(np.float32)
    safe = np.where(extent > 0, extent, 1.0).astype(np.float64)
    q = np.rint((pts - lo.astype(np.float64)) / safe * top)
    return np.clip(q, 0, top).astype(dtype), lo, extent


def dequantise(q: np.ndarray, lo: np.ndarray, extent: np.ndarray, bits: int) -> np.ndarray:
    """Inverse of ``quantise_frame``: positions (Pf, 3) float32, metres."""
    top = (1 << bits) - 1
    return (lo.astype(np.float64) + q.astype(np.float64) / top * extent.astype(np.float64)).astype(np.float32)


# ---------------------------------------------------------------------------------- point coding
def _spread3(v: np.ndarray) -> np.ndarray:
    """Bits of 8-bit values spread to every third bit (b0 -> 0, b1 -> 3, ...)."""
    x = v.astype(np.uint32)
    x = (x | (x << 8)) & np.uint32(0x0300F00F)
    x = (x | (x << 4)) & np.uint32(0x030C30C3)
    x = (x | (x << 2)) & np.uint32(0x09249249)
    return x


def _compact3(x: np.ndarray) -> np.ndarray:
    x = x.astype(np.uint32) & np.uint32(0x09249249)
    x = (x | (x >> 2)) & np.uint32(0x030C30C3)
    x = (x | (x >> 4)) & np.uint32(0x0300F00F)
    x = (x | (x >> 8)) & np.uint32(0x000000FF)
    return x.astype(np.uint8)


def morton_codes(q: np.ndarray) -> np.ndarray:
    """Morton (Z-order) code of 8-bit points (Pf, 3): x in bit 0, y in bit 1, z in bit 2 of each triple."""
    return _spread3(q[:, 0]) | (_spread3(q[:, 1]) << 1) | (_spread3(q[:, 2]) << 2)


def morton_order(q: np.ndarray) -> np.ndarray:
    """Order in which a frame's 8-bit points (Pf, 3) are stored: by Morton code, ties kept in input order."""
    return np.argsort(morton_codes(q), kind="stable")


def varint_encode(values: np.ndarray) -> bytes:
    """LEB128 (7 bits a byte, low first, high bit = more) of non-negative integers < 2**28."""
    v = np.asarray(values, np.uint32)
    if len(v) == 0:
        return b""
    nb = 1 + (v >= 1 << 7).astype(np.int64) + (v >= 1 << 14) + (v >= 1 << 21)
    start = np.concatenate([[0], np.cumsum(nb)[:-1]])
    out = np.zeros(int(nb.sum()), np.uint8)
    for k in range(4):
        has = nb > k
        byte = (v[has] >> np.uint32(7 * k)) & np.uint32(0x7F)
        more = (nb[has] > k + 1).astype(np.uint8) << 7
        out[start[has] + k] = byte.astype(np.uint8) | more
    return out.tobytes()


def varint_decode(data: bytes | np.ndarray, count: int) -> np.ndarray:
    """Inverse of ``varint_encode``: the first ``count`` integers (uint32)."""
    b = np.frombuffer(data, np.uint8) if isinstance(data, (bytes, bytearray, memoryview)) else np.asarray(data, np.uint8)
    ends = np.flatnonzero(b < 0x80)[:count]
    if len(ends) < count:
        raise ValueError(f"varint stream holds {len(ends)} values, {count} expected: the block is damaged; download it again")
    starts = np.concatenate([[0], ends[:-1] + 1])
    out = np.zeros(count, np.uint32)
    for k in range(4):
        has = starts + k <= ends
        out[has] |= (b[starts[has] + k].astype(np.uint32) & np.uint32(0x7F)) << np.uint32(7 * k)
    return out


# ---------------------------------------------------------------------------------- block coding
@numba.njit(cache=True, nogil=True)
def _spread3_one(v):
    x = np.uint32(v)
    x = (x | (x << np.uint32(8))) & np.uint32(0x0300F00F)
    x = (x | (x << np.uint32(4))) & np.uint32(0x030C30C3)
    x = (x | (x << np.uint32(2))) & np.uint32(0x09249249)
    return x


@numba.njit(cache=True, nogil=True)
def _radix_order24(codes, a, b):
    """Stable order of 24-bit codes (what ``np.argsort(kind="stable")`` gives): three passes of
    a least-significant-byte-first counting sort. ``a`` and ``b`` are scratch of codes' length."""
    n = codes.shape[0]
    for i in range(n):
        a[i] = i
    count = np.zeros(257, dtype=np.int64)
    for shift in (0, 8, 16):
        count[:] = 0
        for i in range(n):
            count[((codes[i] >> np.uint32(shift)) & np.uint32(0xFF)) + 1] += 1
        for d in range(256):
            count[d + 1] += count[d]
        for i in range(n):
            j = a[i]
            d = (codes[j] >> np.uint32(shift)) & np.uint32(0xFF)
            b[count[d]] = j
            count[d] += 1
        a, b = b, a
    return a[:n]


@numba.njit(cache=True, nogil=True)
def _unique24_kernel(keys):
    n = keys.shape[0]
    o = _radix_order24(keys, np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64))
    inv = np.empty(n, dtype=np.int64)
    uniq = np.empty(n, dtype=np.uint32)
    counts = np.zeros(n, dtype=np.int64)
    u = -1
    for t in range(n):
        k = keys[o[t]]
        if u < 0 or uniq[u] != k:
            u += 1
            uniq[u] = k
        inv[o[t]] = u
        counts[u] += 1
    return uniq[: u + 1].copy(), inv, counts[: u + 1].copy()


def _unique24(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``np.unique(keys, return_inverse=True, return_counts=True)`` of keys below 2**24, by radix sort."""
    uniq, inv, counts = _unique24_kernel(np.ascontiguousarray(keys, dtype=np.uint32))
    return uniq, inv, counts


@numba.njit(cache=True, nogil=True)
def _code_frames_kernel(pts, off):
    """8-bit quantisation, Morton order and varint gaps of every frame of a block at once.

    The same arithmetic, in the same order, as ``quantise_frame``, ``dequantise``,
    ``morton_order`` and ``varint_encode`` frame by frame (so the bytes are identical); frame i's
    points are ``pts[off[i]:off[i + 1]]``. Returns the boxes (F, 2, 3), each frame's varint bytes
    in ``buf[4 off[i]:]`` with their count, the points' stored order (indices into ``pts``) and
    each frame's largest quantisation error (NaN for an empty frame).
    """
    F = off.shape[0] - 1
    P = pts.shape[0]
    top = 255.0
    boxes = np.zeros((F, 2, 3), dtype=np.float32)
    order = np.empty(P, dtype=np.int64)
    buf = np.empty(4 * P, dtype=np.uint8)
    nbytes = np.zeros(F, dtype=np.int64)
    errs = np.full(F, np.nan, dtype=np.float64)
    most = 0
    for i in range(F):
        most = max(most, off[i + 1] - off[i])
    tmp_a = np.empty(most, dtype=np.int64)
    tmp_b = np.empty(most, dtype=np.int64)
    for i in range(F):
        a = off[i]
        b = off[i + 1]
        n = b - a
        if n == 0:
            continue
        lo = np.empty(3, dtype=np.float32)
        ext = np.empty(3, dtype=np.float32)
        for c in range(3):
            mn = np.float64(pts[a, c])
            mx = mn
            for j in range(a + 1, b):
                v = np.float64(pts[j, c])
                if v < mn:
                    mn = v
                if v > mx:
                    mx = v
            lo[c] = np.float32(mn)
            ext[c] = np.float32(mx - np.float64(lo[c]))
            boxes[i, 0, c] = lo[c]
            boxes[i, 1, c] = ext[c]
        codes = np.empty(n, dtype=np.uint32)
        err = np.float32(0.0)
        for j in range(n):
            code = np.uint32(0)
            for c in range(3):
                lo64 = np.float64(lo[c])
                e64 = np.float64(ext[c])
                safe = e64 if ext[c] > 0 else 1.0
                qv = np.rint((np.float64(pts[a + j, c]) - lo64) / safe * top)
                if qv < 0.0:
                    qv = 0.0
                if qv > top:
                    qv = top
                qi = np.uint8(qv)
                dq = np.float32(lo64 + np.float64(qi) / top * e64)
                d = abs(dq - pts[a + j, c])
                if d > err:
                    err = d
                code |= _spread3_one(qi) << np.uint32(c)
            codes[j] = code
        errs[i] = err
        o = _radix_order24(codes, tmp_a, tmp_b)  # stable: ties keep the input order
        prev = np.uint32(0)
        w = 4 * a
        for j in range(n):
            order[a + j] = a + o[j]
            v = codes[o[j]] - prev
            prev = codes[o[j]]
            while v >= np.uint32(0x80):
                buf[w] = np.uint8((v & np.uint32(0x7F)) | np.uint32(0x80))
                v = v >> np.uint32(7)
                w += 1
            buf[w] = np.uint8(v)
            w += 1
        nbytes[i] = w - 4 * a
    return boxes, buf, nbytes, order, errs


# ---------------------------------------------------------------------------------- colours
def color_runs_encode(index: np.ndarray) -> bytes:
    """Palette indices (uint8) as runs: for each run of equal indices, the index byte, then the
    run's length as a LEB128 varint (``varint_encode``)."""
    idx = np.asarray(index, np.uint8)
    if len(idx) == 0:
        return b""
    starts = np.concatenate([[0], np.flatnonzero(idx[1:] != idx[:-1]) + 1])
    lengths = np.diff(np.concatenate([starts, [len(idx)]]))
    # interleave: index byte, then the varint bytes of its length
    nb = 1 + (lengths >= 1 << 7).astype(np.int64) + (lengths >= 1 << 14) + (lengths >= 1 << 21)
    out = np.zeros(int((1 + nb).sum()), np.uint8)
    pos = np.concatenate([[0], np.cumsum(1 + nb)[:-1]])
    out[pos] = idx[starts]
    var = np.frombuffer(varint_encode(lengths), np.uint8)
    vpos = np.concatenate([[0], np.cumsum(nb)[:-1]])
    for k in range(4):
        has = nb > k
        out[pos[has] + 1 + k] = var[vpos[has] + k]
    return out.tobytes()


def color_runs_decode(data: bytes | np.ndarray, count: int) -> np.ndarray:
    """Inverse of ``color_runs_encode``: ``count`` palette indices (uint8)."""
    b = np.frombuffer(data, np.uint8) if isinstance(data, (bytes, bytearray, memoryview)) else np.asarray(data, np.uint8)
    out = np.empty(count, np.uint8)
    i = f = 0
    while i < len(b):
        k = int(b[i])
        i += 1
        n = shift = 0
        while True:
            if i >= len(b):
                raise ValueError("colour runs end inside a run length: the block is damaged; download it again")
            v = int(b[i])
            i += 1
            n |= (v & 0x7F) << shift
            shift += 7
            if v < 0x80:
                break
        if f + n > count:
            raise ValueError(f"colour runs hold more than {count} points: the block is damaged; download it again")
        out[f : f + n] = k
        f += n
    if f != count:
        raise ValueError(f"colour runs hold {f} points, {count} expected: the block is damaged; download it again")
    return out



def palette_colors(colors: np.ndarray, max_colors: int = 256, seed: int = 0) -> tuple[np.ndarray, np.ndarray, int]:
    """A palette of at most ``max_colors`` colours and each point's index into it.

    Parameters
    ----------
    colors : ndarray of shape (P, 3), uint8

    Returns
    -------
    palette : ndarray of shape (K, 3), uint8
    index : ndarray of shape (P,), uint8
    max_error : int
        Largest difference of a channel between a colour and its palette entry (0: exact, which
        it is whenever there are at most ``max_colors`` distinct colours).
    """
    c = np.asarray(colors, np.uint8).reshape(-1, 3)
    key = (c[:, 0].astype(np.uint32) << 16) | (c[:, 1].astype(np.uint32) << 8) | c[:, 2]
    uniq, inv, _ = _unique24(key)  # np.unique's result, by radix sort (keys are 24-bit)
    ucol = np.stack([(uniq >> 16) & 255, (uniq >> 8) & 255, uniq & 255], axis=1).astype(np.uint8)
    if len(uniq) <= max_colors:
        return ucol, inv.astype(np.uint8), 0
    from scipy.spatial import cKDTree

    # more colours: cluster the occupied cells of a 5-6-5 bit RGB grid (at most 65,536, weighted by
    # their point counts), starting from the most popular cells, with a few Lloyd iterations
    cell = ((c[:, 0].astype(np.uint32) >> 3) << 11) | ((c[:, 1].astype(np.uint32) >> 2) << 5) | (c[:, 2] >> 3)
    ucell, cinv, counts = _unique24(cell)
    means = np.stack([np.bincount(cinv, weights=c[:, k].astype(np.float64), minlength=len(ucell)) for k in range(3)], axis=1) / counts[:, None]
    if len(ucell) <= max_colors:
        centres, assign = means, np.arange(len(ucell))
    else:
        centres = means[np.argsort(-counts, kind="stable")[:max_colors]].copy()
        for _ in range(6):
            _, assign = cKDTree(centres).query(means)
            w = np.bincount(assign, weights=counts, minlength=max_colors)
            sums = np.stack([np.bincount(assign, weights=means[:, k] * counts, minlength=max_colors) for k in range(3)], axis=1)
            used = w > 0
            centres[used] = sums[used] / w[used, None]
        _, assign = cKDTree(centres).query(means)
    palette = np.clip(np.rint(centres), 0, 255).astype(np.uint8)
    index = assign[cinv].astype(np.uint8)
    err = int(np.abs(palette[index].astype(np.int16) - c.astype(np.int16)).max())
    return palette, index, err


# ---------------------------------------------------------------------------------- blocks
def _thin(n_points: int, limit: int) -> np.ndarray | None:
    if n_points <= limit:
        return None
    return np.linspace(0, n_points - 1, limit).round().astype(np.int64)


def _pack_frames(
    joints: np.ndarray,
    clouds: Sequence[np.ndarray] | None,
    colors: Sequence[np.ndarray | None] | None,
    params: PackageParams,
) -> tuple[bytes, dict[str, Any], list[float]]:
    """One block: ``count`` frames' boxes, point offsets, joints, positions and colours.

    Returns the bytes, the block's section table and each frame's largest quantisation error (m).
    """
    count = int(joints.shape[0])
    bits = params.position_bits
    coded = bits == 8 and params.morton_varint
    boxes = np.zeros((count, 2, 3), np.float32)
    offsets = np.zeros(count + 1, np.uint32)
    streams = np.zeros(count + 1, np.uint32)
    q_parts, c_parts, errors = [], [], []
    with_colors = bool(colors is not None and params.include_colors and all(c is not None for c in colors))
    if coded:  # every frame in one kernel call (the same bytes as the loop below, a frame at a time)
        thinned = [_thin(len(clouds[i]) if clouds is not None else 0, params.max_points_per_frame) for i in range(count)]
        parts = [np.zeros((0, 3), np.float32) if clouds is None else (clouds[i] if thinned[i] is None else clouds[i][thinned[i]])
                 for i in range(count)]
        offsets[1:] = np.cumsum([len(p) for p in parts])
        pts = np.ascontiguousarray(np.concatenate(parts) if parts else np.zeros((0, 3), np.float32), dtype=np.float32)
        boxes, buf, nbytes, order, errs = _code_frames_kernel(pts, offsets.astype(np.int64))
        streams[1:] = np.cumsum(nbytes)
        starts = 4 * offsets[:-1].astype(np.int64)
        q_parts = [buf[starts[i] : starts[i] + nbytes[i]] for i in range(count)]
        errors = [float(np.float32(e)) for e in errs[np.diff(offsets) > 0]]
        if with_colors:
            cols = [colors[i] if thinned[i] is None else colors[i][thinned[i]] for i in range(count)]
            allc = np.concatenate(cols) if cols else np.zeros((0, 3), np.uint8)
            c_parts = [allc[order]]
    for i in range(0 if coded else count):
        pts = clouds[i] if clouds is not None else np.zeros((0, 3), np.float32)
        keep = _thin(len(pts), params.max_points_per_frame)
        if keep is not None:
            pts = pts[keep]
        q, lo, ext = quantise_frame(pts, bits)
        boxes[i, 0], boxes[i, 1] = lo, ext
        offsets[i + 1] = offsets[i] + len(pts)
        if len(pts):
            errors.append(float(np.abs(dequantise(q, lo, ext, bits) - pts).max()))
        order = None
        if coded:
            order = morton_order(q)
            codes = morton_codes(q)[order]
            data = varint_encode(np.diff(codes, prepend=np.uint32(0)))
            q_parts.append(np.frombuffer(data, np.uint8))
            streams[i + 1] = streams[i] + len(data)
        else:
            q_parts.append(q)
        if with_colors:
            col = colors[i]
            col = col[keep] if keep is not None else col
            c_parts.append(col[order] if order is not None else col)
    sections: dict[str, list[int]] = {}
    chunks: list[bytes] = []
    pos = 0

    def put(name: str, arr: np.ndarray) -> None:
        nonlocal pos
        data = np.ascontiguousarray(arr).astype(arr.dtype.newbyteorder("<"), copy=False).tobytes()
        sections[name] = [pos, len(data)]
        pad = (-len(data)) % _ALIGN
        chunks.append(data + b"\0" * pad)
        pos += len(data) + pad

    put("boxes", boxes)
    put("offsets", offsets)
    put("joints", np.ascontiguousarray(joints, dtype=np.float32))
    dtype = np.uint8 if bits == 8 else np.uint16
    if coded:
        put("streams", streams)
    put("positions", np.concatenate(q_parts) if q_parts else np.zeros((0, 3), dtype))
    table: dict[str, Any] = {"frames": count, "points": int(offsets[-1]), "sections": sections}
    if with_colors:
        cols = np.concatenate(c_parts).astype(np.uint8) if c_parts else np.zeros((0, 3), np.uint8)
        if params.color_palette:
            palette, index, cerr = palette_colors(cols)
            put("palette", palette)
            runs = color_runs_encode(index)
            if len(runs) < len(index):  # points in Morton order: neighbours mostly share a colour
                put("color_runs", np.frombuffer(runs, np.uint8))
            else:
                put("color_index", index)
            table["color_error"] = cerr
        else:
            put("colors", cols)
    return b"".join(chunks), table, errors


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


# ---------------------------------------------------------------------------------- encoder
def encode_package(result: Any, *, names: Mapping[str, str] | Sequence[str] | None = None, params: PackageParams = PackageParams()) -> dict[str, bytes]:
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

    Returns
    -------
    dict of str to bytes
        ``"manifest.json"`` and the block files it lists, in loading order.
    """
    graph = result.to_json()
    latency = (graph.get("quality") or {}).get("latency")
    return encode_graph(list(result.motions), graph, splices_of(result), latency=latency, names=names, params=params)


def encode_graph(
    motions: Sequence[Motion],
    graph: Mapping[str, Any],
    splices: Sequence[SpliceFrames] = (),
    *,
    latency: list[dict[str, Any]] | None = None,
    names: Mapping[str, str] | Sequence[str] | None = None,
    params: PackageParams = PackageParams(),
) -> dict[str, bytes]:
    """Encode motions + graph.json + spliced frames (the parts of a GraphResult) as a viewer package.

    ``motions[i]`` belongs to ``graph["motions"][i]``. Inputs are not changed. ``latency`` is the
    core's per-pair switch-latency list (graph.json ``quality.latency``); when None it is
    computed with the core's function (``graph_latency``). See ``encode_package`` for the rest.
    """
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

    def add_block(holds: dict[str, Any], data: bytes, table: dict[str, Any], errs: list[float]) -> None:
        name = f"b{len(blocks):03d}.bin"
        files[name] = data
        blocks.append({"file": name, "bytes": len(data), "holds": holds, **table})
        errors.extend(errs)

    def motion_blocks(mid: str, frames: np.ndarray, role: str) -> None:
        mo = by_id[mid]
        runs = _runs(frames, params.frames_per_block)
        if not blocks and runs and runs[0][1] > params.first_block_frames:  # a small first block
            f0, c0 = runs[0]
            k = params.first_block_frames
            runs[0:1] = [(f0, k), (f0 + k, c0 - k)]
        for first, count in runs:
            sel = range(first, first + count)
            clouds = [mo.cloud(f) for f in sel] if mo.has_cloud else None
            cols = [mo.cloud_colors(f) for f in sel] if mo.colors is not None else None
            data, table, errs = _pack_frames(mo.joints[first : first + count], clouds, cols, params)
            add_block({"kind": "motion", "motion": mid, "first": first, "count": count, "role": role}, data, table, errs)
            release(mo)  # a mapped cloud (motion.streamed): the block's pages go back once it is packed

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
        data, table, errs = _pack_frames(np.asarray(sp.joints, np.float32), clouds, cols, params)
        splice_block[k] = len(blocks)
        add_block({"kind": "splice", "splice": k, "count": c}, data, table, errs)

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


# ---------------------------------------------------------------------------------- decoder
def decode_package(files: Mapping[str, bytes]) -> dict[str, Any]:
    """Read a package back (tests, tools): the manifest and each block's arrays.

    Returns
    -------
    dict
        ``{"manifest": dict, "blocks": [ {"boxes": (C, 2, 3) float32, "offsets": (C + 1,) uint32,
        "joints": (C, J, 3) float32, "positions": (Pb, 3) float32 decoded metres,
        "colors": (Pb, 3) uint8 or None}, ... ]}`` in manifest order.
    """
    if MANIFEST not in files:
        raise ValueError(f"not a viewer package: no {MANIFEST} among {sorted(files)[:5]}")
    manifest = json.loads(files[MANIFEST])
    if manifest.get("format") not in FORMATS:
        raise ValueError(f"unknown package format {manifest.get('format')!r}; this decoder reads {list(FORMATS)}")
    bits = int(manifest["quantisation"]["position_bits"])
    qtype = np.dtype("<u1" if bits == 8 else "<u2")
    J = len(manifest["joint_names"])
    out = []
    for b in manifest["blocks"]:
        data = files[b["file"]]
        if len(data) != b["bytes"]:
            raise ValueError(f"block {b['file']} has {len(data)} bytes, the manifest says {b['bytes']}: download it again")
        sec = b["sections"]

        def arr(name: str, dtype: str | np.dtype, shape: tuple[int, ...]) -> np.ndarray:
            off, ln = sec[name]
            return np.frombuffer(data, dtype=dtype, count=ln // np.dtype(dtype).itemsize, offset=off).reshape(shape)

        C, P = b["frames"], b["points"]
        boxes = arr("boxes", "<f4", (C, 2, 3))
        offsets = arr("offsets", "<u4", (C + 1,))
        if manifest["quantisation"].get("coding", "raw") == "morton-varint":
            streams = arr("streams", "<u4", (C + 1,))
            raw = arr("positions", "u1", (sec["positions"][1],))
            q = np.empty((P, 3), np.uint8)
            for i in range(C):
                a, z = offsets[i], offsets[i + 1]
                codes = np.cumsum(varint_decode(raw[streams[i] : streams[i + 1]], int(z - a)), dtype=np.uint32)
                q[a:z, 0], q[a:z, 1], q[a:z, 2] = _compact3(codes), _compact3(codes >> 1), _compact3(codes >> 2)
        else:
            q = arr("positions", qtype, (P, 3))
        pos = np.empty((P, 3), np.float32)
        for i in range(C):
            a, z = offsets[i], offsets[i + 1]
            pos[a:z] = dequantise(q[a:z], boxes[i, 0], boxes[i, 1], bits)
        out.append(
            {
                "boxes": boxes,
                "offsets": offsets,
                "joints": arr("joints", "<f4", (C, J, 3)),
                "positions": pos,
                "colors": _colors(sec, arr, P),
            }
        )
    return {"manifest": manifest, "blocks": out}


def _colors(sec: Mapping[str, Any], arr: Any, P: int) -> np.ndarray | None:
    if "colors" in sec:
        return arr("colors", "u1", (P, 3))
    if "palette" in sec:
        palette = arr("palette", "u1", (sec["palette"][1] // 3, 3))
        if "color_runs" in sec:
            return palette[color_runs_decode(arr("color_runs", "u1", (sec["color_runs"][1],)), P)]
        return palette[arr("color_index", "u1", (P,))]
    return None


def quantisation_step_m(extent: np.ndarray, bits: int) -> np.ndarray:
    """Quantisation step per axis (m) of a frame whose box has size ``extent`` (3,)."""
    return np.asarray(extent, np.float64) / ((1 << bits) - 1)


__all__ = [
    "FORMAT",
    "MANIFEST",
    "PackageParams",
    "SpliceFrames",
    "decode_package",
    "dequantise",
    "encode_graph",
    "encode_package",
    "motion_order",
    "palette_colors",
    "color_runs_encode",
    "color_runs_decode",
    "morton_codes",
    "morton_order",
    "varint_decode",
    "varint_encode",
    "quantise_frame",
    "quantisation_step_m",
    "shown_frames",
    "graph_latency",
    "splices_of",
]
