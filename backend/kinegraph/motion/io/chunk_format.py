"""Reading and checking one capture chunk (backend/docs/wire-format.md, "Chunk contents").

``parse_chunk`` never trusts the file: it reads each array's header from the zip before
loading it, so an absurd declared size is refused without allocating it, and it checks every
shape, dtype and value the wire format promises. It raises ``ChunkError`` with the HTTP status
the API answers (400 not an npz, 413 too large, 422 wrong contents).
"""

from __future__ import annotations

import io
import math
import os
import zipfile
from dataclasses import dataclass
from typing import Any

import numpy as np

from kinegraph.motion.io.npz import read_npy_header

REQUIRED = ("timestamps_us", "joints", "joint_conf")
OPTIONAL = ("valid", "points", "point_offsets", "colors")
KNOWN = REQUIRED + OPTIONAL
#: Decoded bytes per frame and per point a chunk may hold besides joints (8-byte dtypes at most).
_ITEM_MAX = 8


class ChunkError(ValueError):
    """A chunk that cannot be stored; ``status`` is the HTTP answer."""

    def __init__(self, status: int, detail: str) -> None:
        super().__init__(detail)
        self.status = status
        self.detail = detail


@dataclass(frozen=True)
class Chunk:
    """The checked arrays of one chunk (``Fc`` frames, ``Pc`` points, ``J`` joints)."""

    timestamps_us: np.ndarray  # (Fc,) int64
    joints: np.ndarray  # (Fc, J, 3) float32
    joint_conf: np.ndarray  # (Fc, J) uint8
    valid: np.ndarray  # (Fc,) bool
    points: np.ndarray | None  # (Pc, 3) float32
    point_offsets: np.ndarray | None  # (Fc + 1,) int64
    colors: np.ndarray | None  # (Pc, 3) uint8

    @property
    def n_frames(self) -> int:
        return int(self.joints.shape[0])

    @property
    def n_points(self) -> int:
        return 0 if self.points is None else int(self.points.shape[0])


def _source(data: Any) -> Any:
    """A seekable binary file for ``data``: bytes, a path (a stored or spooled chunk) or a file."""
    if isinstance(data, (bytes, bytearray, memoryview)):
        return io.BytesIO(data)
    if isinstance(data, (str, os.PathLike)):
        return open(data, "rb")
    return data


def _headers(fh: Any, max_member_bytes: int) -> dict[str, tuple[tuple[int, ...], np.dtype]]:
    """Each member's declared (shape, dtype), read from its ``.npy`` header without inflating it.

    Unknown members are refused, and so is a member whose inflated size differs from what its
    header declares (a zero-filled tail would otherwise be inflated for nothing).
    """
    try:
        zf = zipfile.ZipFile(fh)
        infos = zf.infolist()
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as exc:
        raise ChunkError(400, f"chunk is not an .npz file ({exc}); send the bytes of numpy.savez") from None
    out = {}
    for info in infos:
        member = info.filename
        if not member.endswith(".npy"):
            raise ChunkError(400, f"chunk member {member!r} is not a .npy array; send the bytes of numpy.savez")
        if member[:-4] not in KNOWN:
            raise ChunkError(422, f"chunk member {member!r} is not an array of the wire format; a chunk holds only "
                                  f"{', '.join(KNOWN)} (backend/docs/wire-format.md)")
        if member[:-4] in out:
            raise ChunkError(422, f"chunk member {member!r} appears twice")
        if info.file_size > max_member_bytes:
            raise ChunkError(413, f"array {member[:-4]!r} is {info.file_size} bytes uncompressed, more than the "
                                  f"chunk limit of {max_member_bytes}; send fewer frames per chunk")
        try:
            with zf.open(info) as f:
                shape, _fortran, dtype = read_npy_header(f)
                header_len = f.tell()
        except (ValueError, OSError, EOFError, zipfile.BadZipFile, RuntimeError) as exc:
            raise ChunkError(400, f"chunk member {member!r} is not a readable .npy array ({exc})") from None
        if dtype.hasobject:
            raise ChunkError(422, f"array {member[:-4]!r} holds Python objects; only numeric arrays are accepted")
        declared = math.prod(int(d) for d in shape) * dtype.itemsize
        if declared > max_member_bytes:
            raise ChunkError(413, f"array {member[:-4]!r} declares shape {tuple(shape)} ({declared} bytes), more than "
                                  f"the chunk limit of {max_member_bytes} bytes per array; send fewer frames per chunk")
        if info.file_size != header_len + declared:
            raise ChunkError(400, f"chunk member {member!r} holds {info.file_size - header_len} bytes of data but its "
                                  f"header declares shape {tuple(shape)} of {dtype} ({declared} bytes): damaged or "
                                  f"padded; send the bytes of numpy.savez")
        out[member[:-4]] = (tuple(int(d) for d in shape), dtype)
    return out


def _load(fh: Any) -> dict[str, np.ndarray]:
    try:
        fh.seek(0)
        with np.load(fh, allow_pickle=False) as npz:
            return {k: npz[k] for k in npz.files}
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, RuntimeError) as exc:
        raise ChunkError(400, f"chunk is not a readable .npz file ({exc})") from None


def _check_declared(headers: dict[str, tuple[tuple[int, ...], np.dtype]], fc: int, n_joints: int) -> None:
    """Shapes and dtypes of every member as declared, and the chunk's decoded total, before loading."""
    from kinegraph.motion.io import budget

    pc = headers["points"][0][0] if "points" in headers else 0
    want = {"timestamps_us": ((fc,), "iu", "int64"), "joints": ((fc, n_joints, 3), "f", "float32"),
            "joint_conf": ((fc, n_joints), "iub", "uint8"), "valid": ((fc,), "bui", "bool"),
            "points": ((pc, 3), "f", "float32"), "point_offsets": ((fc + 1,), "iu", "int64"),
            "colors": ((pc, 3), "ui", "uint8")}
    total = 0
    for name, (shape, dtype) in headers.items():
        wshape, kinds, wdtype = want[name]
        if dtype.kind not in kinds or dtype.itemsize > _ITEM_MAX:
            raise ChunkError(422, f"{name} must be {wdtype}, got {dtype}")
        if shape != wshape:
            what = {"timestamps_us": " like joints", "point_offsets": " (frames + 1)", "colors": " like points"}.get(name, "")
            raise ChunkError(422, f"{name} must have shape {wshape}{what}, got {shape}")
        total += math.prod(shape) * dtype.itemsize
    # the arrays once loaded, plus one cast copy of each
    budget.check("chunk", f"a chunk of {fc} frames and {pc} points", 2 * total)


def _kind(name: str, a: np.ndarray, kinds: str, want: str) -> None:
    if a.dtype.kind not in kinds:
        raise ChunkError(422, f"{name} must be {want}, got {a.dtype}")


def parse_chunk(data: Any, n_joints: int, max_frames: int, max_points: int) -> Chunk:
    """Check and read one chunk for a capture of ``n_joints`` joints.

    Every member's shape and dtype is checked from its ``.npy`` header, and the chunk's total
    decoded size against what ``max_frames``/``max_points`` allow (and the request's decode
    budget), before any array is inflated.

    Parameters
    ----------
    data : bytes, path or binary file
        The chunk's ``.npz`` (bytes, or the file it was streamed to).
    n_joints : int
        J of the capture (the joint count every chunk must have).
    max_frames, max_points : int
        Limits per chunk (settings ``max_chunk_frames``, ``max_chunk_points``).

    Returns
    -------
    Chunk
        Arrays cast to the wire format's dtypes.
    """
    fh = _source(data)
    try:
        return _parse(fh, n_joints, max_frames, max_points)
    finally:
        if fh is not data:
            fh.close()


def _parse(data: Any, n_joints: int, max_frames: int, max_points: int) -> Chunk:
    max_member = max(max_frames * n_joints * 3 * 8, max_points * 3 * 8, (max_frames + 1) * 8) + 4096
    headers = _headers(data, max_member)
    missing = [k for k in REQUIRED if k not in headers]
    if missing:
        raise ChunkError(422, f"chunk lacks the array(s) {missing}; a chunk holds timestamps_us, joints, joint_conf "
                              f"(and optionally valid, points, point_offsets, colors)")
    shape = headers["joints"][0]
    if len(shape) != 3 or shape[2] != 3:
        raise ChunkError(422, f"joints must have shape (Fc, J, 3), got {shape}")
    fc = shape[0]
    if fc < 1:
        raise ChunkError(422, "a chunk needs at least one frame")
    if fc > max_frames:
        raise ChunkError(413, f"chunk has {fc} frames, more than the limit of {max_frames}; split it")
    if shape[1] != n_joints:
        raise ChunkError(422, f"joints has {shape[1]} joints per frame but the capture has {n_joints}")
    if "points" in headers:
        ps = headers["points"][0]
        if len(ps) != 2 or ps[1] != 3:
            raise ChunkError(422, f"points must have shape (Pc, 3), got {ps}")
        if ps[0] > max_points:
            raise ChunkError(413, f"chunk has {ps[0]} points, more than the limit of {max_points}; split it")
    _check_declared(headers, fc, n_joints)
    a = _load(data)
    t, j, c = a["timestamps_us"], a["joints"], a["joint_conf"]
    _kind("timestamps_us", t, "iu", "int64")
    _kind("joints", j, "f", "float32")
    _kind("joint_conf", c, "iub", "uint8")
    if t.shape != (fc,):
        raise ChunkError(422, f"timestamps_us must have shape ({fc},) like joints, got {t.shape}")
    if c.shape != (fc, n_joints):
        raise ChunkError(422, f"joint_conf must have shape ({fc}, {n_joints}), got {c.shape}")
    if not np.isfinite(j).all():
        raise ChunkError(422, "joints contain NaN or infinite coordinates; write zero rows for untracked joints")
    if np.abs(j).max(initial=0) > 1e3:
        raise ChunkError(422, "joints hold coordinates beyond 1000 m; joints are metres in camera space")
    if c.size and (c.min() < 0 or c.max() > 2):
        raise ChunkError(422, "joint_conf must be 0 (not tracked), 1 (inferred) or 2 (tracked)")
    if fc > 1 and (np.diff(t.astype(np.int64)) < 0).any():
        raise ChunkError(422, "timestamps_us decrease inside the chunk; they must not decrease")
    if "valid" in a:
        v = a["valid"]
        if v.shape != (fc,) or v.dtype.kind not in "bui":
            raise ChunkError(422, f"valid must be bool of shape ({fc},), got {v.dtype} {v.shape}")
        valid = v.astype(bool)
    else:
        valid = (c > 0).any(axis=1)
    pts = offs = cols = None
    if ("points" in a) != ("point_offsets" in a):
        raise ChunkError(422, "points and point_offsets go together; send both or neither")
    if "colors" in a and "points" not in a:
        raise ChunkError(422, "colors without points; send points and point_offsets too")
    if "points" in a:
        pts, offs = a["points"], a["point_offsets"]
        _kind("points", pts, "f", "float32")
        _kind("point_offsets", offs, "iu", "int64")
        if offs.shape != (fc + 1,):
            raise ChunkError(422, f"point_offsets must have shape ({fc + 1},) (frames + 1), got {offs.shape}")
        offs = offs.astype(np.int64)
        if offs[0] != 0 or offs[-1] != pts.shape[0] or (np.diff(offs) < 0).any():
            raise ChunkError(422, f"point_offsets must start at 0, not decrease, and end at len(points) = {pts.shape[0]}")
        if not np.isfinite(pts).all():
            raise ChunkError(422, "points contain NaN or infinite coordinates; drop invalid depth pixels")
        if np.abs(pts).max(initial=0) > 1e3:
            raise ChunkError(422, "points hold coordinates beyond 1000 m; points are metres in camera space")
        pts = pts.astype(np.float32)
        if "colors" in a:
            cols = a["colors"]
            if cols.shape != pts.shape or cols.dtype.kind not in "ui" or (cols.size and (cols.min() < 0 or cols.max() > 255)):
                raise ChunkError(422, f"colors must be uint8 of shape {pts.shape}, got {cols.dtype} {cols.shape}")
            cols = cols.astype(np.uint8)
    return Chunk(t.astype(np.int64), j.astype(np.float32), c.astype(np.uint8), valid, pts, offs, cols)


def join_chunks(chunks: list[Chunk]) -> dict[str, np.ndarray | None]:
    """Concatenate chunks in order into motion arrays (point offsets made global).

    Raises ``ChunkError`` (422) when timestamps decrease across chunks or only some chunks
    carry a cloud.
    """
    t = np.concatenate([c.timestamps_us for c in chunks])
    if t.size > 1 and (np.diff(t) < 0).any():
        raise ChunkError(422, "timestamps_us decrease from one chunk to the next; they must not decrease")
    out: dict[str, np.ndarray | None] = {
        "timestamps_us": t,
        "joints": np.concatenate([c.joints for c in chunks]),
        "joint_conf": np.concatenate([c.joint_conf for c in chunks]),
        "valid": np.concatenate([c.valid for c in chunks]),
        "points": None, "point_offsets": None, "colors": None,
    }
    with_cloud = [c.points is not None for c in chunks]
    if any(with_cloud):
        if not all(with_cloud):
            raise ChunkError(422, "only some chunks carry a point cloud; send points in every chunk or in none")
        out["points"] = np.concatenate([c.points for c in chunks])
        offs, base = [np.zeros(1, np.int64)], 0
        for c in chunks:
            offs.append(c.point_offsets[1:] + base)
            base += c.n_points
        out["point_offsets"] = np.concatenate(offs)
        with_colors = [c.colors is not None for c in chunks]
        if any(with_colors):
            if not all(with_colors):
                raise ChunkError(422, "only some chunks carry colors; send colors in every chunk or in none")
            out["colors"] = np.concatenate([c.colors for c in chunks])
    return out
