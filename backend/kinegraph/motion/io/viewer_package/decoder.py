"""The viewer package read back (tests, tools): the manifest and each block's arrays.

The tablet's own reader is ``viewer/src/codec.js``; this one is the format's reference in Python.
"""

from __future__ import annotations

import json
from typing import Any, Mapping

import numpy as np

from kinegraph.motion.io.viewer_package.codec import color_runs_decode, dequantise, morton_decode, varint_decode
from kinegraph.motion.io.viewer_package.format import FORMATS, MANIFEST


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
                q[a:z] = morton_decode(codes)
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
