"""A capture's life between its rows and the blob store: chunks stored once each, the gaps still
to upload, and the state moves open -> finishing -> finished (or back to open).

The routes of api/captures.py and the ``finish_capture`` job (jobs/finish_capture.py) call these;
joining the chunks is ``services.capture_assembly``, removing them afterwards
``services.chunk_cleanup``. A state move is one conditional UPDATE: it happens only when the
capture is still in the state (and waits on the job) the caller saw, so two finishes racing, or
a job and a new finish, never both win. ``last_frame`` is the live preview's newest frame.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from sqlalchemy import update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from kinegraph.blobs import BlobStorage
from kinegraph.db.models import Capture, CaptureChunk
from kinegraph.motion.io.budget import decode_budget
from kinegraph.motion.io.chunk_format import parse_chunk
from kinegraph.services.chunk_cleanup import chunk_folder
from kinegraph.services.errors import ServiceError
from kinegraph.services.store import StoredNpz


def gaps(received: list[int], end: int) -> list[tuple[int, int]]:
    """The numbers in 0..end-1 absent from the sorted ``received``, as inclusive (first, last) ranges.

    Its size grows with the number of gaps, not with the sequence numbers: one chunk numbered
    9,999 gives one range, never a list of 9,999 numbers.
    """
    out, nxt = [], 0
    for s in received:
        if s >= end:
            break
        if s > nxt:
            out.append((nxt, s - 1))
        nxt = max(nxt, s + 1)
    if nxt < end:
        out.append((nxt, end - 1))
    return out


def chunk_key(capture_id: str, seq: int, digest: str) -> str:
    """The blob key of chunk ``seq`` of a capture (under ``chunk_cleanup.chunk_folder``)."""
    return f"{chunk_folder(capture_id)}/{seq:07d}-{digest[:16]}.npz"


def already_stored(db: Session, capture_id: str, seq: int, digest: str) -> bool:
    """True when these bytes (SHA-256 ``digest``) are stored as ``seq``; ``ServiceError`` 409 when
    other bytes are."""
    old = db.get(CaptureChunk, (capture_id, seq))
    if old is not None and old.sha256 != digest:
        raise ServiceError(409, f"a different chunk is already stored as number {seq}")
    return old is not None


def store_chunk(db: Session, blobs: BlobStorage, settings: Any, c: Capture, seq: int, spooled: Path, size: int,
                digest: str) -> bool:
    """Check and store one chunk of capture ``c`` from the file ``spooled`` (``size`` bytes, SHA-256
    ``digest``, already compared with what the client sent); commits its row. Returns False when
    these bytes were stored before (the same number uploaded again, or concurrently).

    Raises ``ServiceError`` 409 when other bytes are stored as ``seq`` or the capture is no longer
    open, and ``ChunkError`` (its own status) when the chunk breaks the wire format.
    """
    if already_stored(db, c.id, seq, digest):
        return False
    if c.status != "open":
        raise ServiceError(409, f"the capture is {c.status}; open a new capture for more frames")
    with decode_budget(settings.max_decode_bytes):
        chunk = parse_chunk(spooled, c.n_joints, settings.max_chunk_frames, settings.max_chunk_points)
    key = blobs.put_file(chunk_key(c.id, seq, digest), spooled)
    db.add(CaptureChunk(capture_id=c.id, seq=seq, sha256=digest, frames=chunk.n_frames, points=chunk.n_points,
                        size_bytes=size, blob_key=key))
    try:
        db.commit()
    except IntegrityError:  # the same number uploaded concurrently
        db.rollback()
        already_stored(db, c.id, seq, digest)
        return False
    return True


def move_capture(db: Session, capture_id: str, was: tuple[str, str | None], **values: Any) -> bool:
    """Set ``values`` on the capture (``status``, ``motion_id``, ``finish_job_id``, ``finish_error``)
    if it is still ``was`` = (status, finish job id); True when it moved. Not committed."""
    status, job_id = was
    res = db.execute(update(Capture).where(Capture.id == capture_id, Capture.status == status,
                                           Capture.finish_job_id == job_id).values(**values))
    return res.rowcount == 1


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


def last_frame(blobs: BlobStorage, key: str, points: int) -> dict[str, Any]:
    """The last frame of stored chunk ``key``: ``valid``, ``joints`` (J, 3) and at most ``points``
    cloud points (P, 3), evenly thinned, as JSON lists rounded to 0.1 mm."""
    valid, joints, cloud = _cached_frame(blobs, key, blobs.size(key), points)
    return {"valid": valid, "joints": joints.tolist(), "points": np.round(cloud.astype(np.float64), 4).tolist()}
