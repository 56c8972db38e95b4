"""One viewer-package block: a run of frames' boxes, point offsets, joints, positions and colours,
each a section aligned to ``ALIGN`` bytes (the table of sections goes into the manifest)."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from kinegraph.motion.io.viewer_package.codec import (
    color_runs_encode, dequantise, morton_codes, morton_order, palette_colors, quantise_frame, varint_encode,
)
from kinegraph.motion.io.viewer_package.format import ALIGN, PackageParams
from kinegraph.motion.io.viewer_package.kernels import code_frames


def _thin(n_points: int, limit: int) -> np.ndarray | None:
    if n_points <= limit:
        return None
    return np.linspace(0, n_points - 1, limit).round().astype(np.int64)


def pack_frames(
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
        boxes, buf, nbytes, order, errs = code_frames(pts, offsets.astype(np.int64))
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
        pad = (-len(data)) % ALIGN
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
