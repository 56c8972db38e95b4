"""Live preview of a capture being recorded: the newest frame of its newest chunk, for the editor.

The kiosk operator watches the take in the editor while the agent uploads it chunk by chunk
(backend/docs/wire-format.md): this answers the skeleton of the last frame received and an
evenly thinned sample of its cloud, small enough to poll twice a second (read from the stored
chunk by ``services.captures.last_frame``).
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Query

from kinegraph.api.captures import CaptureDep, public
from kinegraph.api.deps import BlobsDep, SettingsDep
from kinegraph.services.captures import last_frame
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
    frame = last_frame(blobs, last.blob_key, points)
    return {"capture": status, "seq": last.seq, "frame": status["frames"] - 1, "joint_set": c.joint_set, **frame}
