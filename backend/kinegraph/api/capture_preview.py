"""Live preview of a capture being recorded: the newest frame of its newest chunk, for the editor.

The kiosk operator watches the take in the editor while the agent uploads it chunk by chunk
(backend/docs/wire-format.md): this answers the skeleton of the last frame received and an
evenly thinned sample of its cloud, small enough to poll twice a second.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np
from fastapi import APIRouter, Query

from kinegraph.api.captures import CaptureDep, public
from kinegraph.api.deps import BlobsDep, SettingsDep
from kinegraph.services.store import StoredNpz
from kinegraph.api.auth import Reader

router = APIRouter(prefix="/captures", tags=["captures"])


@router.get("/{capture_id}/preview")
def preview(_: Reader, c: CaptureDep, blobs: BlobsDep, settings: SettingsDep,
            points: int = Query(3000, ge=0, le=50_000, description="at most this many cloud points")) -> dict[str, Any]:
    """The capture's status and its newest received frame: ``joints`` (J, 3) metres, ``valid``, ``points`` (P, 3)."""
    status = public(c).model_dump(mode="json")
    if not c.chunks:
        return {"capture": status, "seq": None, "frame": None}
    last = max(c.chunks, key=lambda ch: ch.seq)
    if c.status == "finished" and not blobs.exists(last.blob_key):
        # the chunk files went once the capture was finished: the take is its motion now
        return {"capture": status, "seq": last.seq, "frame": None, "motion_id": c.motion_id}
    frame = _last_frame(blobs, last.blob_key, points)
    return {"capture": status, "seq": last.seq, "frame": status["frames"] - 1, "joint_set": c.joint_set, **frame}


#: points read at a time when sampling the last frame's cloud (768 kB)
_BLOCK = 65_536


@lru_cache(maxsize=32)
def _cached_frame(blobs: Any, key: str, size: int, points: int) -> tuple[bool, np.ndarray, np.ndarray]:
    """(valid, joints (J, 3), sampled cloud (n, 3)) of a stored chunk's last frame, read by slices
    (the chunk was checked when stored): a poll reads a few kB, never the whole chunk, and a
    repeated poll of the same chunk reads nothing. Arrays are cached (at most 600 kB an entry),
    not their JSON lists."""
    with StoredNpz(blobs.open(key)) as z:
        f = z.shape("joints")[0] - 1
        joints = np.round(z.rows("joints", f, f + 1)[0].astype(np.float64), 4)
        if "valid" in z.members:
            valid = bool(z.rows("valid", f, f + 1)[0])
        else:
            valid = bool((z.rows("joint_conf", f, f + 1) > 0).any())
        cloud = np.zeros((0, 3), np.float32)
        if points > 0 and "points" in z.members and "point_offsets" in z.members:
            a, b = (int(v) for v in z.rows("point_offsets", f, f + 2))
            if b > a:
                idx = np.linspace(a, b - 1, num=min(points, b - a), dtype=np.int64)
                # the sampled points, read a block at a time: a frame of 2,000,000 points is never held
                cloud = np.concatenate([z.rows("points", i, min(b, i + _BLOCK))[idx[(idx >= i) & (idx < i + _BLOCK)] - i]
                                        for i in range(a, b, _BLOCK)]).astype(np.float32)
    return valid, joints, cloud


def _last_frame(blobs, key: str, points: int) -> dict[str, Any]:
    valid, joints, cloud = _cached_frame(blobs, key, blobs.size(key), points)
    return {"valid": valid, "joints": joints.tolist(), "points": np.round(cloud.astype(np.float64), 4).tolist()}
