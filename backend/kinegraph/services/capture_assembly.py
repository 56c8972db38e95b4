"""Joining a capture's chunks into one stored motion by streaming (the work of ``finish``).

The chunks are read and checked one at a time. The skeleton arrays (a few MB even for an hour)
are gathered in memory; the cloud is written straight into the ``points.npy`` member of the
output ``.npz`` as each chunk is read, and colours go to a side file copied in afterwards, so
memory stays at one chunk plus the skeleton however long the take is. The result is the same
file ``kinegraph.motion.io.save_npz`` writes (its members are copied from a skeleton-only
``save_npz``), written to a temporary file of the store and put in place whole
(``BlobStorage.put_file``: a rename in the folder, one upload to a bucket): readers see the whole
motion or none. Its digest is ``services.store.motion_digest`` of the motion, computed
by streaming the file back.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import os
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO, Callable, Sequence

import numpy as np

from kinegraph.blobs import BlobStorage
from kinegraph.services.store import hash_array
from kinegraph.motion.io.chunk_format import ChunkError, parse_chunk
from kinegraph.motion.types import Motion

#: bytes copied per read when streaming cloud members (bounds the copy buffers)
COPY_BLOCK = 1024 * 1024


@dataclass(frozen=True)
class ChunkRef:
    """Where one stored chunk is and what its row says it holds."""

    seq: int
    blob_key: str
    frames: int
    points: int


@dataclass(frozen=True)
class CaptureHeader:
    """The motion fields a capture fixes before any frame arrives."""

    name: str
    fps: float
    joint_set: str
    joint_names: tuple[str, ...]
    sensor: str = ""
    intrinsics: dict[str, Any] | None = None
    source: str = ""
    meta: dict[str, Any] | None = None


@dataclass(frozen=True)
class AssembledMotion:
    """Summary of a motion written by ``assemble_motion`` (what its ``MotionRow`` holds)."""

    key: str
    frames: int
    joints: int
    points: int
    valid_frames: int
    sha256: str
    size_bytes: int


def _npy_header(f: BinaryIO, shape: tuple[int, ...], dtype: np.dtype) -> None:
    np.lib.format.write_array_header_1_0(
        f, {"shape": shape, "fortran_order": False, "descr": np.lib.format.dtype_to_descr(np.dtype(dtype))})


def _skip_npy_header(f: BinaryIO) -> None:
    version = np.lib.format.read_magic(f)
    if version == (1, 0):
        np.lib.format.read_array_header_1_0(f)
    else:
        np.lib.format.read_array_header_2_0(f)


def _hash_member(h: Any, zf: zipfile.ZipFile, name: str, shape: tuple[int, ...], dtype: np.dtype) -> None:
    """Feed a streamed ``.npy`` member to ``h`` like ``services.store.hash_array`` without loading it."""
    h.update(name.encode())
    h.update(f"{np.dtype(dtype).str}{shape}".encode())
    with zf.open(f"{name}.npy") as f:
        _skip_npy_header(f)
        while block := f.read(COPY_BLOCK):
            h.update(block)


def assemble_motion(
    blobs: BlobStorage,
    chunks: Sequence[ChunkRef],
    header: CaptureHeader,
    key: str,
    *,
    max_frames: int,
    max_points: int,
    progress: Callable[[int, int], None] | None = None,
) -> AssembledMotion:
    """Join ``chunks`` in order into the native ``.npz`` motion blob ``key``, streaming the cloud.

    Parameters
    ----------
    blobs : BlobStorage
        Holds the chunk blobs and receives the motion.
    chunks : sequence of ChunkRef
        Chunks 0..N-1 in order; each is read and checked again (``parse_chunk``).
    header : CaptureHeader
        Name, frame rate, joint set and the other fields of the motion.
    key : str
        Blob key of the motion (``services.store.motion_key``); replaced atomically, so writing the
        same motion again (a retried job) leaves one complete blob.
    max_frames, max_points : int
        Per-chunk limits (settings ``max_chunk_frames``, ``max_chunk_points``).
    progress : callable(done, total), optional
        Called after each chunk; may raise to stop (the temporary file is removed).

    Returns
    -------
    AssembledMotion
        Frames F, joints J, points P, valid frames, ``motion_digest`` and size of the blob.

    Raises
    ------
    ChunkError
        (422) timestamps decrease from one chunk to the next, only some chunks carry a cloud or
        colours, or a chunk no longer matches its row; nothing is stored then.
    """
    if not chunks:
        raise ValueError("a motion needs at least one chunk; upload chunk 0 first")
    n_joints = len(header.joint_names)
    n_frames = sum(c.frames for c in chunks)
    n_points = sum(c.points for c in chunks)
    # the skeleton of the whole take, (F,), (F, J, 3), (F, J), (F,), (F + 1,)
    t = np.empty(n_frames, np.int64)
    joints = np.empty((n_frames, n_joints, 3), np.float32)
    conf = np.empty((n_frames, n_joints), np.uint8)
    valid = np.empty(n_frames, bool)
    offsets = np.zeros(n_frames + 1, np.int64)
    # written to a temporary file of the store (beside the motion in the folder store, in scratch for
    # a bucket) and put in place whole by put_file: no reader sees half a motion
    tmp = blobs.temp_path(key)
    colors_tmp: Path | None = None
    try:
        with open(tmp, "wb") as out:
            zf = zipfile.ZipFile(out, "w", zipfile.ZIP_STORED, allowZip64=True)
            points_f = colors_f = None
            try:
                has_cloud = has_colors = None
                f0 = p0 = 0
                for i, ref in enumerate(chunks):
                    ch = parse_chunk(blobs.get(ref.blob_key), n_joints, max_frames, max_points)
                    if ch.n_frames != ref.frames or ch.n_points != ref.points:
                        raise ChunkError(422, f"chunk {ref.seq} holds {ch.n_frames} frames and {ch.n_points} "
                                              f"points but was stored as {ref.frames} and {ref.points}; "
                                              f"upload it again")
                    if f0 and ch.timestamps_us[0] < t[f0 - 1]:
                        raise ChunkError(422, "timestamps_us decrease from one chunk to the next; "
                                              "they must not decrease")
                    if has_cloud is None:
                        has_cloud, has_colors = ch.points is not None, ch.colors is not None
                        if has_cloud:
                            points_f = zf.open("points.npy", "w", force_zip64=True)
                            _npy_header(points_f, (n_points, 3), np.float32)
                        if has_colors:
                            colors_tmp = blobs.temp_path(key)
                            colors_f = open(colors_tmp, "wb")
                    if (ch.points is not None) != has_cloud:
                        raise ChunkError(422, "only some chunks carry a point cloud; "
                                              "send points in every chunk or in none")
                    if (ch.colors is not None) != has_colors:
                        raise ChunkError(422, "only some chunks carry colors; "
                                              "send colors in every chunk or in none")
                    f1 = f0 + ch.n_frames
                    t[f0:f1], joints[f0:f1] = ch.timestamps_us, ch.joints
                    conf[f0:f1], valid[f0:f1] = ch.joint_conf, ch.valid
                    if has_cloud:
                        offsets[f0 + 1:f1 + 1] = ch.point_offsets[1:] + p0
                        points_f.write(np.ascontiguousarray(ch.points, "<f4").data)
                        if has_colors:
                            colors_f.write(np.ascontiguousarray(ch.colors).data)
                    f0, p0 = f1, p0 + ch.n_points
                    del ch
                    if progress is not None:
                        progress(i + 1, len(chunks))
                if points_f is not None:
                    points_f.close()
                if colors_f is not None:
                    colors_f.close()
                    colors_f = None
                    with zf.open("colors.npy", "w", force_zip64=True) as m, open(colors_tmp, "rb") as src:
                        _npy_header(m, (n_points, 3), np.uint8)
                        while block := src.read(COPY_BLOCK):
                            m.write(block)
                    colors_tmp.unlink()
                    colors_tmp = None
                skeleton = Motion(
                    name=header.name, fps=header.fps, timestamps_us=t, joints=joints, joint_conf=conf, valid=valid,
                    joint_set=header.joint_set, joint_names=tuple(header.joint_names), sensor=header.sensor,
                    intrinsics=header.intrinsics, source=header.source, meta=dict(header.meta or {}))
                try:
                    skeleton.validate()
                except (ValueError, TypeError) as exc:
                    raise ChunkError(422, f"the joined chunks are not a valid motion: {exc}") from None
                from kinegraph.motion.io import save_npz

                small = io.BytesIO()
                save_npz(skeleton, small)
                with zipfile.ZipFile(small) as sk:
                    for info in sk.infolist():
                        zf.writestr(info.filename, sk.read(info), zipfile.ZIP_STORED)
                if has_cloud:
                    with zf.open("point_offsets.npy", "w", force_zip64=True) as m:
                        np.lib.format.write_array(m, offsets, allow_pickle=False)
                zf.close()
                out.flush()
                os.fsync(out.fileno())
            except BaseException:
                for handle in (points_f, colors_f, zf):
                    with contextlib.suppress(Exception):
                        if handle is not None:
                            handle.close()
                raise
        h = hashlib.sha256()
        for name, a in (("timestamps_us", t), ("joints", joints), ("joint_conf", conf), ("valid", valid)):
            hash_array(h, name, a)
        with zipfile.ZipFile(tmp) as zr:
            if has_cloud:
                _hash_member(h, zr, "points", (n_points, 3), np.float32)
                hash_array(h, "point_offsets", offsets)
            else:
                hash_array(h, "points", None)
                hash_array(h, "point_offsets", None)
            if has_colors:
                _hash_member(h, zr, "colors", (n_points, 3), np.uint8)
            else:
                hash_array(h, "colors", None)
        size = tmp.stat().st_size
        blobs.put_file(key, tmp)
    except BaseException:
        for p in (tmp, colors_tmp):
            if p is not None:
                with contextlib.suppress(FileNotFoundError):
                    p.unlink()
        raise
    return AssembledMotion(key=key, frames=n_frames, joints=n_joints, points=n_points if has_cloud else 0,
                           valid_frames=int(valid.sum()), sha256=h.hexdigest(), size_bytes=size)


# ---------------------------------------------------------------- capture rows
def capture_header(capture: Any) -> CaptureHeader:
    """The motion fields of a ``Capture`` row (source ``capture:<id>``, meta ``capture_id``)."""
    return CaptureHeader(name=capture.name, fps=capture.fps, joint_set=capture.joint_set,
                         joint_names=tuple(capture.joint_names), sensor=capture.sensor or "",
                         intrinsics=capture.intrinsics, source=f"capture:{capture.id}",
                         meta={"capture_id": capture.id})


def chunk_refs(capture: Any, last_seq: int) -> list[ChunkRef]:
    """References to chunks 0..``last_seq`` of a ``Capture`` row, in order (all must be stored)."""
    have = {ch.seq: ch for ch in capture.chunks}
    missing = [i for i in range(last_seq + 1) if i not in have]
    if missing:
        raise ValueError(f"chunk(s) {missing[:10]} of capture {capture.id} are not stored; upload them first")
    return [ChunkRef(i, have[i].blob_key, have[i].frames, have[i].points) for i in range(last_seq + 1)]


def motion_row(motion_id: str, header: CaptureHeader, done: AssembledMotion) -> Any:
    """The ``MotionRow`` of an assembled motion (not added to any session)."""
    from kinegraph.db.models import MotionRow

    return MotionRow(id=motion_id, name=header.name[:200] or "motion", fps=float(header.fps), frames=done.frames,
                     joints=done.joints, joint_set=header.joint_set, points=done.points,
                     valid_frames=done.valid_frames, sensor=(header.sensor or "")[:64],
                     source=(header.source or "")[:500], blob_key=done.key, sha256=done.sha256,
                     size_bytes=done.size_bytes)
