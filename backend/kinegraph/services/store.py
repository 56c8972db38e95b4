"""Motions and graph versions between the database rows and the blob store.

A motion's arrays are one native ``.npz`` blob (``kinegraph.motion.io.save_npz``); its row
holds the summary the API lists. A graph version's files live under ``versions/<id>/``:
``result/`` (``GraphResult.save``: graph.json and its arrays, laid out by
``kinegraph.motion.io.result_store``, which alone knows the files) and ``package/`` (the viewer
package). The version row copies graph.json's ``quality`` and ``health`` for listing; the stored
graph.json is the one source of them. Versions written before issue 11 also hold a copy of
graph.json at ``versions/<id>/graph.json``, which nothing reads any more.
"""

from __future__ import annotations

import hashlib
import io
from typing import Any, Callable

import numpy as np
from sqlalchemy.orm import Session

from kinegraph.blobs import BlobStorage
from kinegraph.db.models import GraphVersion, MotionRow, new_id
from kinegraph.motion.types import Motion

#: a version's stored result, inside its folder
RESULT_DIR = "result"

_ARRAYS = ("timestamps_us", "joints", "joint_conf", "valid", "points", "point_offsets", "colors")


def motion_digest(motion: Motion) -> str:
    """SHA-256 over a motion's arrays (shape, dtype and bytes), independent of the file format."""
    h = hashlib.sha256()
    for name in _ARRAYS:
        hash_array(h, name, getattr(motion, name))
    return h.hexdigest()


def hash_array(h: Any, name: str, a: np.ndarray | None) -> None:
    """Feed one named array (or its absence) to the hash ``h``: the unit of ``motion_digest``,
    shared with the streamed capture assembly so both give the same digest."""
    h.update(name.encode())
    if a is None:
        h.update(b"-")
        return
    a = np.ascontiguousarray(a)
    h.update(f"{a.dtype.str}{a.shape}".encode())
    h.update(a.tobytes())


def motion_key(motion_id: str) -> str:
    return f"motions/{motion_id}.npz"


def store_motion(db: Session, blobs: BlobStorage, motion: Motion, motion_id: str | None = None) -> MotionRow:
    """Validate ``motion``, write its blob atomically and add (not commit) its row."""
    from kinegraph.motion.io import save_npz

    motion.validate()
    mid = motion_id or new_id()
    buf = io.BytesIO()
    save_npz(motion, buf)
    data = buf.getvalue()
    key = blobs.put(motion_key(mid), data)
    row = MotionRow(
        id=mid, name=motion.name[:200] or "motion", fps=float(motion.fps), frames=motion.n_frames,
        joints=motion.n_joints, joint_set=motion.joint_set,
        points=0 if motion.points is None else int(motion.points.shape[0]),
        valid_frames=int(motion.valid.sum()), sensor=(motion.sensor or "")[:64], source=(motion.source or "")[:500],
        blob_key=key, sha256=motion_digest(motion), size_bytes=len(data),
    )
    db.add(row)
    return row


def load_motion(blobs: BlobStorage, row: MotionRow) -> Motion:
    """The stored motion of ``row`` (named as the row is named now).

    The skeleton is read; the cloud stays in the blob's file, memory-mapped
    (``io.npz.open_npz_mapped``; a bucket's object is downloaded to scratch first, the mapping
    outlives the scratch file), so a build reads each motion's frames when a step needs them and
    ``motion.streamed.release`` gives their pages back (issue 16).
    """
    from kinegraph.motion.io.npz import open_npz_mapped

    with blobs.local_copy(row.blob_key) as path:
        m = open_npz_mapped(path, source="upload.npz")  # the source name load_npz gave a blob read from bytes
    return m.replace(name=row.name) if m.name != row.name else m


def frame_arrays(motion: Motion, start: int, stop: int, points: bool = True) -> dict[str, np.ndarray]:
    """The arrays of frames ``start .. stop-1`` of ``motion``, point offsets re-based to 0.

    Returns
    -------
    dict of str to ndarray
        ``timestamps_us`` (n,), ``joints`` (n, J, 3), ``joint_conf`` (n, J), ``valid`` (n,) and,
        when the motion has a cloud and ``points`` is true, ``points`` (P', 3),
        ``point_offsets`` (n + 1,) and optionally ``colors`` (P', 3).
    """
    if not 0 <= start < stop <= motion.n_frames:
        raise ValueError(f"frame range {start}..{stop} is outside the motion's 0..{motion.n_frames}; "
                         f"use 0 <= start < stop <= {motion.n_frames}")
    out = {
        "timestamps_us": motion.timestamps_us[start:stop].copy(),
        "joints": motion.joints[start:stop].copy(),
        "joint_conf": motion.joint_conf[start:stop].copy(),
        "valid": motion.valid[start:stop].copy(),
    }
    if points and motion.points is not None and motion.point_offsets is not None:
        a, b = int(motion.point_offsets[start]), int(motion.point_offsets[stop])
        out["points"] = motion.points[a:b].copy()
        out["point_offsets"] = (motion.point_offsets[start : stop + 1] - a).astype(np.int64)
        if motion.colors is not None:
            out["colors"] = motion.colors[a:b].copy()
    return out


class StoredNpz:
    """Rows of the arrays of a stored ``.npz`` blob, read by slices without loading the file.

    Stored motions are uncompressed zips (``save_npz``, ``services.capture_assembly``), so a member's
    data sits at a fixed offset in the file: ``rows(name, a, b)`` seeks there and reads only rows
    ``a..b-1``. A deflated member (a blob from elsewhere) is read forward instead, still in
    bounded pieces. Use as a context manager.
    """

    def __init__(self, source: Any) -> None:
        """``source``: a seekable binary file (``BlobStorage.open``, closed with this) or a path."""
        import zipfile

        self._f = source if hasattr(source, "read") else open(source, "rb")
        self._zip = zipfile.ZipFile(self._f)
        self.members: dict[str, tuple[tuple[int, ...], np.dtype, int | None, Any]] = {}
        for info in self._zip.infolist():
            if not info.filename.endswith(".npy"):
                continue
            with self._zip.open(info) as m:
                version = np.lib.format.read_magic(m)
                read = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
                shape, fortran, dtype = read(m)
                header_len = m.tell()
            if fortran and len(shape) > 1:
                raise ValueError(f"array {info.filename!r} is stored in Fortran order; stored motions are C order")
            start = None
            if info.compress_type == zipfile.ZIP_STORED:
                self._f.seek(info.header_offset + 26)
                n, extra = np.frombuffer(self._f.read(4), "<u2")
                start = info.header_offset + 30 + int(n) + int(extra) + header_len
            self.members[info.filename[:-4]] = (tuple(shape), dtype, start, info)

    def __enter__(self) -> "StoredNpz":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def close(self) -> None:
        self._zip.close()
        self._f.close()

    def shape(self, name: str) -> tuple[int, ...]:
        return self.members[name][0]

    def rows(self, name: str, a: int, b: int) -> np.ndarray:
        """Rows ``a..b-1`` (along the first axis) of member ``name``."""
        shape, dtype, start, info = self.members[name]
        if not shape:
            return self.whole(name)
        a, b = max(0, a), min(b, shape[0])
        row = int(np.prod(shape[1:], dtype=np.int64)) * dtype.itemsize
        n = max(0, b - a)
        if start is not None:
            self._f.seek(start + a * row)
            buf = self._f.read(n * row)
        else:
            with self._zip.open(info) as m:
                version = np.lib.format.read_magic(m)
                (np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0)(m)
                m.seek(m.tell() + a * row)
                buf = m.read(n * row)
        if len(buf) != n * row:
            raise ValueError(f"array {name!r} of the stored motion is truncated")
        return np.frombuffer(buf, dtype=dtype).reshape((n, *shape[1:]))

    def whole(self, name: str) -> np.ndarray:
        """A small member in full (strings, fps, offsets)."""
        with self._zip.open(self.members[name][3]) as m:
            return np.lib.format.read_array(m, allow_pickle=False)


# ---------------------------------------------------------------- graph versions
def version_prefix(version_id: str) -> str:
    return f"versions/{version_id}"


def write_version(blobs: BlobStorage, version_id: str, result: Any,
                  package: Callable[[], dict[str, bytes] | None] | None = None,
                  saved: Callable[[], None] | None = None) -> str:
    """Write the files of graph version ``version_id`` in place at once (``BlobStorage.atomic_dir``):
    ``result/`` (``result.save``, graph.json without spaces) and, when ``package`` returns files,
    ``package/``.

    ``saved`` runs once the result is written, before ``package`` (a job checks for a cancel and
    reports progress there); either may raise, and then nothing of the version is left. Returns the
    version's blob prefix. ``ValueError`` for a package file name that is not a plain file name.
    """
    prefix = version_prefix(version_id)
    with blobs.atomic_dir(prefix) as d:
        result.save(d / RESULT_DIR, compact=True)
        if saved is not None:
            saved()
        files = package() if package is not None else None
        if files is not None:
            (d / "package").mkdir()
            for name, data in files.items():
                if "/" in name or name.startswith("."):
                    raise ValueError(f"viewer package file name {name!r} is not a plain file name")
                (d / "package" / name).write_bytes(data)
    return prefix


def result_prefix(version: GraphVersion) -> str:
    """The blob folder of a version's stored result (``GraphResult.load`` reads it)."""
    return f"{version.blob_prefix}/{RESULT_DIR}"


def graph_key(version: GraphVersion) -> str:
    """The blob key of a version's graph.json."""
    from kinegraph.motion.io.result_store import GRAPH_FILE

    return f"{result_prefix(version)}/{GRAPH_FILE}"


def read_graph_json(blobs: BlobStorage, version: GraphVersion) -> bytes:
    return blobs.get(graph_key(version))


def load_result(blobs: BlobStorage, version: GraphVersion) -> Any:
    """The ``GraphResult`` of a version (skeletons, splices, deformed clouds, repair report; the
    captured clouds are the motions': ``GraphResult.with_captured_clouds``)."""
    from kinegraph.motion.result import GraphResult

    with blobs.local_copy(result_prefix(version)) as d:  # a download for a bucket
        return GraphResult.load(d)


def read_skeletons(blobs: BlobStorage, version: GraphVersion, graph: dict[str, Any], motions: list[int]) -> Any:
    """Prepared skeletons ``[(joints, valid)]`` of some motions of a version and its joint masks,
    read from the stored result without the rest (``io.result_store.read_skeletons``);
    ``KeyError`` when the version kept none."""
    from kinegraph.motion.io.result_store import read_skeletons as read

    return read(graph, lambda name: blobs.open(f"{result_prefix(version)}/{name}"), motions)


def package_key(version: GraphVersion, name: str) -> str:
    return f"{version.blob_prefix}/package/{name}"


def summary(graph: dict[str, Any], key: str) -> dict[str, Any] | None:
    """A top-level object of graph.json (``quality``, ``health``), or None when absent."""
    v = graph.get(key)
    return v if isinstance(v, dict) else None


def sweep_orphan_versions(db: Session, blobs: BlobStorage, max_age_s: float = 3600.0) -> int:
    """Delete version folders no version row refers to (a job killed between writing and committing).

    Only folders older than ``max_age_s`` are touched, so a job that is saving right now keeps its
    files. Returns how many were removed.
    """
    import time

    from sqlalchemy import select

    dirs = blobs.list_dirs("versions")
    if not dirs:
        return 0
    known = set(db.scalars(select(GraphVersion.id)))
    now, removed = time.time(), 0
    for name, mtime in dirs.items():
        if name not in known and now - mtime > max_age_s:
            blobs.delete(f"versions/{name}")
            removed += 1
    return removed
