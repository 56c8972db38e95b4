"""Motions without HTTP: an uploaded file read into checked motions, and a synthetic body dropped.

``POST /motions`` and ``PATCH /motions/{id}`` (api/motions.py) call these; storing a motion is
``services.store.store_motion``. Refusals are ``ServiceError`` with the message codes the editor
translates (``upload.*``).
"""

from __future__ import annotations

import io

from kinegraph.blobs import BlobStorage
from kinegraph.db.models import MotionRow, new_id
from kinegraph.motion.io.budget import decode_budget
from kinegraph.motion.types import Motion
from kinegraph.services.errors import ServiceError
from kinegraph.services.store import load_motion, motion_digest


def unreadable(exc: ValueError) -> ServiceError:
    """A reader's (or the core's) ValueError as a refusal: its status (422 unless it names a 4xx), its sentence."""
    status = getattr(exc, "status", 422)
    status = status if isinstance(status, int) and 400 <= status < 500 else 422
    detail = getattr(exc, "detail", None) or str(exc) or type(exc).__name__
    return ServiceError(status, detail, code="upload.unreadable", params={"reason": detail})


def read_upload(data: bytes, filename: str, name: str | None, opts: dict, max_decode_bytes: int) -> list[Motion]:
    """The motions of an uploaded file (format detected from its content), each validated.

    Reading is bounded by ``max_decode_bytes``; ``opts`` are the reader options (``unit_scale``,
    ``up``, ``body``, ``time_unit``); ``name`` renames a single-clip file's motion. Refuses
    (``ServiceError``, nothing read is kept) an option the format does not take, an unreadable file
    (the reader's account; 413 over the decode budget), a file with no motion, and a motion with
    no usable frame (no tracked skeleton and no cloud).
    """
    from kinegraph.motion.io import load_motions_bytes

    with decode_budget(max_decode_bytes):
        try:
            motions = load_motions_bytes(data, filename, **opts)
        except TypeError as exc:  # an option the format does not take: name it
            raise ServiceError(422, code="upload.option_not_taken", params={"file": filename, "reason": str(exc)}) from None
        except ValueError as exc:  # the reader's account of what is wrong (its status: 413 over the decode budget)
            raise unreadable(exc) from None
    if not motions:
        raise ServiceError(422, code="upload.no_motion", params={"file": filename})
    if name and len(motions) == 1:
        motions = [motions[0].replace(name=name)]
    for m in motions:
        try:
            m.validate()
        except ValueError as exc:
            raise unreadable(exc) from None
        if not m.valid.any() and (m.points is None or len(m.points) == 0):
            raise ServiceError(422, code="upload.no_usable_frame",
                               params={"file": filename, "frames": m.n_frames, "name": m.name})
    return motions


def drop_synthetic_cloud(row: MotionRow, blobs: BlobStorage) -> str:
    """Store the motion skeleton-only again (a fresh blob, the row updated, not committed); returns
    the key of the bodied blob to remove once the row is committed."""
    from kinegraph.motion.io import save_npz

    m = load_motion(blobs, row)
    meta = {k: v for k, v in m.meta.items() if k not in ("actor", "cloud")}
    bare = m.replace(points=None, point_offsets=None, colors=None, meta=meta)
    buf = io.BytesIO()
    save_npz(bare, buf)
    data = buf.getvalue()
    old = row.blob_key
    row.blob_key = blobs.put(f"motions/{row.id}-bare-{new_id()[:12]}.npz", data)
    row.size_bytes, row.sha256, row.points, row.cloud_synthetic = len(data), motion_digest(bare), 0, False
    return old
