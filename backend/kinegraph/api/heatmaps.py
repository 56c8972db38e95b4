"""DistMotion heat maps for the editor: one ordered motion pair of an animation's current graph.

The map is computed by the service layer (``kinegraph.services.heatmaps``); this is its route.
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Query

from kinegraph.api.animations import VersionDep
from kinegraph.api.deps import BlobsDep
from kinegraph.api.auth import Reader
from kinegraph.services.heatmaps import distance_map

router = APIRouter(prefix="/animations", tags=["animations"])


@router.get("/{animation_id}/distance")
def distance(_: Reader, version: VersionDep, blobs: BlobsDep,
             a: str = Query(description="source motion id of graph.json (rows)"),
             b: str = Query(description="target motion id of graph.json (columns); may equal a"),
             size: int = Query(200, ge=8, le=1000, description="at most this many cells per axis")) -> dict[str, Any]:
    """DistMotion (Eq. 2) of every frame pair of motions ``a`` (rows) and ``b`` (columns), for display.

    ``values[i][j]`` is the least DistMotion (metres summed over joints) of frames
    ``row_frames[i] .. row_frames[i] + step_rows - 1`` of ``a`` against the same span of ``b``
    (null where undefined: invalid frames or windows leaving the motion). With floor alignment
    (``params.align.enabled``) and a != b each pair is compared after its own floor transform; for
    long motions (more than 400,000 pairs) the map is then sampled at the cells' first frames.
    """
    return distance_map(blobs, version, a, b, size)
