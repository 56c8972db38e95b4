"""Clouds kept in their files while a session is built (issue 16, item 1).

A motion opened with ``io.npz.open_npz_mapped`` holds its skeleton in memory and its cloud
(``points``, ``colors``) as read-only memory maps of the stored file: a step reads only the
frames it touches (the kernel pages them in from the file, per frame range), and
``release(motion)`` hands those pages back when the step is done with the motion, so the
process's resident memory holds the clouds of the motions a step is working on, not the
session's. Every array stays an ordinary read-only ``ndarray`` to the code that uses it
(numba kernels, slicing), so the pipeline has one code path for mapped and in-memory clouds;
``release`` is a no-op for clouds held in memory.
"""

from __future__ import annotations

import mmap
from typing import Any

import numpy as np

from kinegraph.motion.types import Motion

__all__ = ["is_mapped", "release", "release_all", "mapped_bytes"]


def _map_of(a: Any) -> mmap.mmap | None:
    while a is not None:
        if isinstance(a, mmap.mmap):
            return a
        if isinstance(a, memoryview):
            a = a.obj
            continue
        a = getattr(a, "base", None)
    return None


def is_mapped(motion: Motion) -> bool:
    """The motion's cloud is a memory map of its file (``open_npz_mapped``)."""
    return motion.points is not None and _map_of(motion.points) is not None


def mapped_bytes(motion: Motion) -> int:
    """Bytes of the motion's cloud arrays that live in its file (0 for an in-memory cloud)."""
    return sum(int(a.nbytes) for a in (motion.points, motion.colors) if a is not None and _map_of(a) is not None)


def release(motion: Motion) -> None:
    """Give back the resident pages of the motion's mapped cloud (read again from the file
    when touched later). Nothing happens to a cloud held in memory."""
    seen: set[int] = set()
    for a in (motion.points, motion.colors):
        mm = _map_of(a) if a is not None else None
        if mm is not None and id(mm) not in seen and not mm.closed:
            seen.add(id(mm))
            mm.madvise(mmap.MADV_DONTNEED)


def release_all(motions: Any) -> None:
    for m in motions:
        if m is not None:
            release(m)

