"""DistMotion heat maps for the editor: one ordered motion pair of a graph version.

Computed on request by the core (``kinegraph.motion.graph.distance.dist_motion``, or
``kinegraph.motion.graph.align.aligned_dist_motion`` when the graph was built with floor alignment)
from the version's prepared skeletons, and reduced to at most ``size`` x ``size`` cells for
display: each cell holds the least DistMotion of the frame pairs it covers, so a local minimum
(a loop or a transition) stays visible however coarse the grid. Served by
``GET /animations/{id}/distance`` (api/heatmaps.py).
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from kinegraph.blobs import BlobStorage
from kinegraph.db.models import GraphVersion
from kinegraph.services.errors import ServiceError
from kinegraph.services.store import read_graph_json, read_skeletons

#: aligned DistMotion of every frame pair up to this many pairs (each pair fits its own alignment:
#: about 1 s here at the most); beyond, the map samples at most ALIGNED_SAMPLES frames per axis
ALIGNED_FULL_PAIRS = 400_000
ALIGNED_SAMPLES = 160


def _pool(D: np.ndarray, step_r: int, step_c: int) -> np.ndarray:
    """Least value of each step_r x step_c cell of D (inf where a cell has no defined pair)."""
    R = math.ceil(D.shape[0] / step_r) * step_r
    C = math.ceil(D.shape[1] / step_c) * step_c
    P = np.full((R, C), np.inf, dtype=np.float64)
    P[: D.shape[0], : D.shape[1]] = D
    return P.reshape(R // step_r, step_r, C // step_c, step_c).min(axis=(1, 3))


def distance_map(blobs: BlobStorage, version: GraphVersion, a: str, b: str, size: int) -> dict[str, Any]:
    """DistMotion (Eq. 2) of every frame pair of motions ``a`` (rows) and ``b`` (columns) of ``version``.

    Returns the JSON answer of ``GET /animations/{id}/distance`` (its fields are described there).
    Raises ``ServiceError`` 422 (``heatmap.unknown_motion``) for a motion id not in the graph and
    404 (``heatmap.no_skeletons``) when the version kept no prepared skeletons.
    """
    from kinegraph.motion.graph.align import aligned_dist_motion, aligned_dist_motion_bounded
    from kinegraph.motion.graph.distance import dist_motion

    graph = json.loads(read_graph_json(blobs, version))
    ids = [m["id"] for m in graph.get("motions", [])]
    for name, mid in (("a", a), ("b", b)):
        if mid not in ids:
            raise ServiceError(422, code="heatmap.unknown_motion", params={"name": name, "id": mid, "ids": ids})
    ia, ib = ids.index(a), ids.index(b)
    try:
        ((A, va), (B, vb)), masks = read_skeletons(blobs, version, graph, [ia, ib])
    except KeyError:
        raise ServiceError(404, code="heatmap.no_skeletons") from None
    params = graph.get("params", {})
    N = int(params.get("window", 5))
    align = params.get("align", {})
    mask = masks[ia] & masks[ib]
    Fa, Fb = A.shape[0], B.shape[0]
    aligned = bool(align.get("enabled")) and ia != ib
    sampled = aligned and Fa * Fb > ALIGNED_FULL_PAIRS
    if aligned and not sampled:
        step_r, step_c = max(1, math.ceil(Fa / size)), max(1, math.ceil(Fb / size))
        D, _ = aligned_dist_motion_bounded(A, va, B, vb, N, mask, (0, Fa - 1), (0, Fb - 1), up_axis=int(align.get("up_axis", 1)))
        H = _pool(D, step_r, step_c)
        rows, cols = np.arange(0, Fa, step_r), np.arange(0, Fb, step_c)
    elif sampled:
        step_r = max(1, math.ceil(Fa / min(size, ALIGNED_SAMPLES)))
        step_c = max(1, math.ceil(Fb / min(size, ALIGNED_SAMPLES)))
        rows, cols = np.arange(0, Fa, step_r), np.arange(0, Fb, step_c)
        H, _T, _planes = aligned_dist_motion(A, va, B, vb, N, mask, rows, cols, up_axis=int(align.get("up_axis", 1)))
    else:
        step_r, step_c = max(1, math.ceil(Fa / size)), max(1, math.ceil(Fb / size))
        if Fa <= 2 * N or Fb <= 2 * N:
            H = np.full((math.ceil(Fa / step_r), math.ceil(Fb / step_c)), np.inf)
        else:
            H = _pool(dist_motion(A, va, B, vb, N, mask).astype(np.float64), step_r, step_c)
        rows, cols = np.arange(0, Fa, step_r), np.arange(0, Fb, step_c)
    finite = H[np.isfinite(H)]
    values = [[round(float(x), 4) if math.isfinite(x) else None for x in row] for row in H]
    return {
        "version_id": version.id, "a": a, "b": b, "frames_a": Fa, "frames_b": Fb, "window": N,
        "aligned": aligned, "reduction": "sample" if sampled else "min",
        "step_rows": step_r, "step_cols": step_c,
        "row_frames": rows.tolist(), "col_frames": cols.tolist(),
        "min": round(float(finite.min()), 4) if finite.size else None,
        "max": round(float(finite.max()), 4) if finite.size else None,
        "values": values,
    }
