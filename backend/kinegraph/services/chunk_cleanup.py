"""Chunk files of finished captures: removed once the motion they joined into is committed.

A capture's chunks are stored under ``captures/<capture id>/`` while it is uploaded
(api/captures.py). Once it is finished — every chunk verified by its SHA-256 on arrival, joined
into the motion blob, the motion row and the "finished" state committed — the chunk files are
only a second copy of the motion, so they are removed (``KINEGRAPH_KEEP_CAPTURE_CHUNKS=true``
keeps them). The chunk rows stay: they carry the received numbers, frame and point counts and
checksums that ``GET /captures/{id}`` answers, and make a repeated upload of a chunk still
answer 200. A server stopped between the commit and the removal leaves the files; start-up
removes them (``sweep_finished_chunks``).
"""

from __future__ import annotations

import logging
from typing import Any

from sqlalchemy import select

from kinegraph.blobs import BlobStorage
from kinegraph.db.models import Capture

log = logging.getLogger(__name__)


def chunk_folder(capture_id: str) -> str:
    """The blob folder of a capture's chunks."""
    return f"captures/{capture_id}"


def remove_chunk_files(blobs: BlobStorage, capture_id: str, keep: bool = False) -> bool:
    """Remove the chunk files of a finished capture (unless ``keep``); True when removed."""
    if keep:
        return False
    try:
        blobs.delete(chunk_folder(capture_id))
    except OSError:  # the motion is committed either way; the next start-up sweeps what is left
        log.exception("could not remove the chunk files of capture %s", capture_id)
        return False
    return True


def sweep_finished_chunks(session_factory: Any, blobs: BlobStorage, keep: bool = False) -> int:
    """Remove the chunk folders of finished captures left by a stop between commit and removal."""
    if keep:
        return 0
    ids = sorted(blobs.list_dirs("captures"))
    removed = 0
    with session_factory() as s:
        for i in range(0, len(ids), 500):
            batch = ids[i:i + 500]
            for cid in s.scalars(select(Capture.id).where(Capture.id.in_(batch), Capture.status == "finished")):
                removed += remove_chunk_files(blobs, cid)
    return removed
