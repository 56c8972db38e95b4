"""The native format: one motion per ``.npz``, every field of ``Motion`` kept.

Arrays are stored as they are (``timestamps_us``, ``joints``, ``joint_conf``, ``valid``, and
``points``/``point_offsets``/``colors`` when the motion has a cloud).  Strings are 0-d unicode
arrays, ``joint_names`` a 1-d unicode array, ``fps`` a 0-d float64, and the dicts
``intrinsics`` and ``meta`` JSON text in 0-d unicode arrays, so the file loads with
``allow_pickle=False``.  ``kinegraph_format`` = ``"kinegraph.motion/1"`` marks the file.

A capture chunk of the wire format (backend/docs/wire-format.md: ``timestamps_us``,
``joints``, ``joint_conf``, optional ``valid`` and cloud arrays, no ``fps``) also loads when
``fps`` is given.
"""

from __future__ import annotations

import io
import json
import math
import mmap
import os
import zipfile
from typing import IO, Any

import numpy as np

from kinegraph.motion.io import budget
from kinegraph.motion.io.errors import ReaderError
from kinegraph.motion.io.text import stem
from kinegraph.motion.types import MAX_FRAMES, MAX_JOINTS, Motion

FORMAT_TAG = "kinegraph.motion/1"
#: Largest cloud accepted (points over all frames): 30 min at 30 fps of 100,000-point clouds.
MAX_POINTS = 200_000_000
_STRINGS = ("name", "joint_set", "sensor", "source")
_KNOWN = {
    "kinegraph_format", "fps", "timestamps_us", "joints", "joint_conf", "valid", "joint_names",
    "points", "point_offsets", "colors", "intrinsics", "meta", *_STRINGS,
}


def read_npy_header(f: IO[bytes]) -> tuple[tuple[int, ...], bool, np.dtype]:
    """Shape, Fortran order and dtype from the header of the ``.npy`` stream ``f`` (format 1.0, else
    read as 2.0), leaving ``f`` at the first byte of data; raises ``ValueError`` for a damaged header."""
    version = np.lib.format.read_magic(f)
    read = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
    return read(f)


def native_header(motion: Motion) -> dict[str, np.ndarray]:
    """The non-frame arrays of a native ``.npz`` (format tag, fps, joint names, name, joint set,
    sensor, source): added to a chunk's frame arrays they make it a motion file ``load_npz`` reads."""
    arrays = {
        "kinegraph_format": np.array(FORMAT_TAG),
        "fps": np.array(float(motion.fps), dtype=np.float64),
        "joint_names": np.array(list(motion.joint_names), dtype=str),
    }
    for key in _STRINGS:
        arrays[key] = np.array(getattr(motion, key), dtype=str)
    return arrays


def save_npz(motion: Motion, path_or_file: str | os.PathLike | IO[bytes], *, compress: bool = False) -> None:
    """Write ``motion`` as a native ``.npz`` (exactly that path: no ``.npz`` is appended).

    Parameters
    ----------
    motion : Motion
        The motion; not changed.
    path_or_file : path or binary file object
        Destination.
    compress : bool
        Deflate the arrays (smaller, slower).

    Raises
    ------
    TypeError
        If ``meta`` or ``intrinsics`` hold values JSON cannot store.
    """
    motion.validate()
    arrays: dict[str, np.ndarray] = {
        **native_header(motion),
        "timestamps_us": motion.timestamps_us,
        "joints": motion.joints,
        "joint_conf": motion.joint_conf,
        "valid": motion.valid,
        "meta": np.array(_to_json(motion.meta, "meta")),
    }
    if motion.intrinsics is not None:
        arrays["intrinsics"] = np.array(_to_json(motion.intrinsics, "intrinsics"))
    if motion.points is not None:
        arrays["points"] = motion.points
        arrays["point_offsets"] = motion.point_offsets
        if motion.colors is not None:
            arrays["colors"] = motion.colors
    saver = np.savez_compressed if compress else np.savez
    if isinstance(path_or_file, (str, os.PathLike)):
        with open(path_or_file, "wb") as fh:
            saver(fh, **arrays)
    else:
        saver(path_or_file, **arrays)


def load_npz(
    path_or_file: str | os.PathLike | IO[bytes] | bytes,
    *,
    source: str | None = None,
    name: str | None = None,
    fps: float | None = None,
) -> Motion:
    """Read a native ``.npz`` motion (or a wire-format chunk when ``fps`` is given).

    Parameters
    ----------
    path_or_file : path, binary file object or bytes
    source : str, optional
        Name used in error messages (default: the path).
    name : str, optional
        Overrides the stored name.
    fps : float, optional
        Frame rate for files that do not store one (capture chunks).

    Raises
    ------
    ReaderError
        Not an npz, arrays missing, of the wrong shape or type, absurd sizes, NaN coordinates.
    """
    if isinstance(path_or_file, (bytes, bytearray, memoryview)):
        src = source or "upload.npz"
        fh: Any = io.BytesIO(bytes(path_or_file))
    elif isinstance(path_or_file, (str, os.PathLike)):
        src = source or os.fspath(path_or_file)
        fh = open(path_or_file, "rb")
    else:
        src = source or getattr(path_or_file, "name", "upload.npz")
        fh = path_or_file
    try:
        return _load(fh, src, name, fps)
    finally:
        if isinstance(path_or_file, (str, os.PathLike)):
            fh.close()


def _load(fh: Any, src: str, name: str | None, fps: float | None, mapped: dict[str, np.ndarray] | None = None) -> Motion:
    _check_sizes(fh, src)
    fh.seek(0)
    try:
        with np.load(fh, allow_pickle=False) as z:
            # arrays of no Motion field are named in meta, never inflated; mapped ones are not read
            data = {k: (mapped[k] if mapped and k in mapped else z[k]) for k in z.files if k in _KNOWN}
            extra = sorted(k for k in z.files if k not in _KNOWN)
    except ValueError as exc:
        raise ReaderError(src, f"cannot load the arrays ({exc}); object arrays are refused — store strings and numbers only") from None
    except (OSError, zipfile.BadZipFile, EOFError) as exc:
        raise ReaderError(src, f"not a readable .npz archive ({exc}); the file may be truncated") from None
    if "depth_mm" in extra and "joints" not in data:
        raise ReaderError(src, "a recorded depth sequence (depth_mm), not a motion: replay it with `kinegraph-capture replay`, "
                               "which segments the person and needs a skeleton stream or tracker")
    for key in ("timestamps_us", "joints", "joint_conf"):
        if key not in data:
            raise ReaderError(src, f"array {key!r} is missing; a motion .npz needs timestamps_us, joints and joint_conf")
    tag = _string(data, "kinegraph_format", src, None)
    if tag is not None and tag != FORMAT_TAG:
        raise ReaderError(src, f"format {tag!r} is not {FORMAT_TAG!r}; this version cannot read it")
    joints = _cast(data["joints"], np.float32, "joints", src, "f")
    conf = _cast(data["joint_conf"], np.uint8, "joint_conf", src, "iu")
    t_us = _cast(data["timestamps_us"], np.int64, "timestamps_us", src, "iu")
    if "valid" in data:
        valid = _cast(data["valid"], bool, "valid", src, "b")
    else:
        valid = (conf > 0).any(axis=-1) if conf.ndim == 2 else np.zeros(0, bool)
    if "fps" in data:
        stored = data["fps"]
        if stored.shape != () or stored.dtype.kind not in "fiu":
            raise ReaderError(src, f"'fps' must be a number, got {stored.dtype} of shape {stored.shape}")
        fps_value = float(stored)
    elif fps is not None:
        fps_value = float(fps)
    else:
        raise ReaderError(src, "no 'fps' array (a capture chunk?): pass fps= to load it")
    if "joint_names" in data:
        jn = data["joint_names"]
        if jn.ndim != 1 or jn.dtype.kind != "U":
            raise ReaderError(src, f"'joint_names' must be a 1-d string array, got {jn.dtype} of shape {jn.shape}")
        joint_names: tuple[str, ...] | None = tuple(str(x) for x in jn)
    else:
        joint_names = None
    kwargs: dict[str, Any] = {}
    for key in ("points", "point_offsets", "colors"):
        if key in data:
            kind, dtype = {"points": ("f", np.float32), "point_offsets": ("iu", np.int64), "colors": ("iu", np.uint8)}[key]
            kwargs[key] = _cast(data[key], dtype, key, src, kind)
    joint_set = _string(data, "joint_set", src, "kinect_v1")
    if joint_names is None:
        try:
            from kinegraph.motion.joints import get_joint_set

            joint_names = get_joint_set(joint_set).names
        except ValueError as exc:
            raise ReaderError(src, str(exc)) from None
    meta = _json(data, "meta", src) or {}
    if not isinstance(meta, dict):
        raise ReaderError(src, "'meta' must hold a JSON object")
    if extra:
        meta = {**meta, "npz_extra_arrays": extra}
    intrinsics = _json(data, "intrinsics", src)
    stored_source = _string(data, "source", src, None)
    try:
        motion = Motion(
            name=name or _string(data, "name", src, None) or stem(src),
            fps=fps_value,
            timestamps_us=t_us,
            joints=joints,
            joint_conf=conf,
            valid=valid,
            joint_set=joint_set,
            joint_names=joint_names,
            sensor=_string(data, "sensor", src, ""),
            intrinsics=intrinsics,
            source=stored_source if stored_source is not None else src,
            meta=meta,
            **kwargs,
        )
        if mapped:
            # the mapped cloud is checked for shapes and offsets here; its coordinates were
            # checked when the file was written (save_npz validates), and a full scan would
            # read the whole cloud, which streaming exists to avoid
            motion.replace(points=None, point_offsets=None, colors=None).validate()
            _check_mapped(motion)
        else:
            motion.validate()
    except (ValueError, TypeError) as exc:
        raise ReaderError(src, str(exc)) from None
    return motion


def _check_mapped(m: Motion) -> None:
    p, o, c = m.points, m.point_offsets, m.colors
    if p is None or o is None:
        raise ValueError("points and point_offsets go together")
    if p.ndim != 2 or p.shape[1] != 3 or p.dtype != np.float32:
        raise ValueError(f"points must be float32 of shape (P, 3), got {p.dtype} {p.shape}")
    if o.shape != (m.n_frames + 1,) or o.dtype != np.int64:
        raise ValueError(f"point_offsets must be int64 of shape {(m.n_frames + 1,)}, got {o.dtype} {o.shape}")
    if o[0] != 0 or o[-1] != p.shape[0] or (np.diff(o) < 0).any():
        raise ValueError("point_offsets must start at 0, not decrease, and end at len(points)")
    if c is not None and (c.shape != p.shape or c.dtype != np.uint8):
        raise ValueError(f"colors must be uint8 of shape {p.shape}, got {c.dtype} {c.shape}")


def open_npz_mapped(path: str | os.PathLike, *, source: str | None = None, name: str | None = None) -> Motion:
    """A native ``.npz`` motion whose cloud (``points``, ``colors``) stays in the file.

    The skeleton arrays are read; the cloud arrays are read-only memory maps of the file's
    uncompressed members, so a step reads only the frames it touches, and
    ``kinegraph.motion.clouds.streamed.release`` gives their pages back when the step is done.
    A deflated file is loaded whole (``load_npz``).

    Raises
    ------
    ReaderError
        As ``load_npz``.
    """
    src = source or os.fspath(path)
    with open(path, "rb") as fh:
        offsets = _stored_members(fh, ("points", "colors"))
        if "points" not in offsets:
            fh.seek(0)
            return _load(fh, src, name, None)
        mm = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
        mapped = {}
        for key, (start, shape, dtype) in offsets.items():
            count = int(np.prod(shape, dtype=np.int64))
            if start + count * dtype.itemsize > len(mm):
                raise ReaderError(src, f"array {key!r} is truncated")
            mapped[key] = np.frombuffer(mm, dtype=dtype, count=count, offset=start).reshape(shape)
        fh.seek(0)
        return _load(fh, src, name, None, mapped=mapped)


def _stored_members(fh: Any, names: tuple[str, ...]) -> dict[str, tuple[int, tuple[int, ...], np.dtype]]:
    """Data offset, shape and dtype of each uncompressed C-order member among ``names``."""
    out = {}
    try:
        zf = zipfile.ZipFile(fh)
        infos = {i.filename[:-4]: i for i in zf.infolist() if i.filename.endswith(".npy")}
        for key in names:
            info = infos.get(key)
            if info is None or info.compress_type != zipfile.ZIP_STORED:
                continue
            with zf.open(info) as m:
                shape, fortran, dtype = read_npy_header(m)
                header_len = m.tell()
            if fortran and len(shape) > 1:
                continue
            fh.seek(info.header_offset + 26)
            n, extra = np.frombuffer(fh.read(4), "<u2")
            out[key] = (info.header_offset + 30 + int(n) + int(extra) + header_len, tuple(shape), np.dtype(dtype))
    except (OSError, zipfile.BadZipFile, ValueError):
        return {}
    return out


def _check_sizes(fh: Any, src: str) -> None:
    """Refuse absurd array sizes from the .npy headers, before reading any data."""
    fh.seek(0)
    head = fh.read(4)
    if not head.startswith(b"PK"):
        raise ReaderError(src, "not an .npz archive (no zip signature)")
    fh.seek(0)
    total = 0
    try:
        zf = zipfile.ZipFile(fh)
        members = zf.infolist()
        for info in members:
            if not info.filename.endswith(".npy"):
                raise ReaderError(src, f"member {info.filename!r} is not a .npy array: this zip is not an .npz")
            with zf.open(info) as m:
                shape, _, dtype = read_npy_header(m)
            key = info.filename[:-4]
            if key in _KNOWN:  # loaded (others are only named): its bytes, and a cast copy when not native
                nbytes = math.prod(int(d) for d in shape) * dtype.itemsize
                total += nbytes * (1 if dtype == _NATIVE.get(key, dtype) else 2)
            limit = {"joints": MAX_FRAMES * MAX_JOINTS * 3, "joint_conf": MAX_FRAMES * MAX_JOINTS,
                     "points": MAX_POINTS * 3, "colors": MAX_POINTS * 3}.get(key, MAX_POINTS + 1)
            size = math.prod(int(d) for d in shape)
            if size > limit:
                raise ReaderError(src, f"array {key!r} of shape {shape} is larger than any motion accepted")
        budget.check(src, f"the arrays of this .npz ({len(members)} members)", total)
    except zipfile.BadZipFile as exc:
        raise ReaderError(src, f"not a readable .npz archive ({exc}); the file may be truncated") from None
    except ValueError as exc:
        if isinstance(exc, ReaderError):
            raise
        raise ReaderError(src, f"damaged .npy header ({exc})") from None


#: The dtype each array is kept in (others are cast, which takes a copy).
_NATIVE = {"timestamps_us": np.dtype(np.int64), "joints": np.dtype(np.float32), "joint_conf": np.dtype(np.uint8),
           "valid": np.dtype(bool), "points": np.dtype(np.float32), "point_offsets": np.dtype(np.int64),
           "colors": np.dtype(np.uint8)}


def _cast(a: np.ndarray, dtype: Any, key: str, src: str, kinds: str) -> np.ndarray:
    if a.dtype.kind not in kinds:
        raise ReaderError(src, f"{key!r} has dtype {a.dtype}, expected {np.dtype(dtype)}")
    if a.dtype == dtype:
        return a
    if a.dtype.kind in "iu" and np.dtype(dtype).kind in "iu" and a.size:
        info = np.iinfo(dtype)
        if a.min() < info.min or a.max() > info.max:
            raise ReaderError(src, f"{key!r} has values outside the range of {np.dtype(dtype)}")
    return a.astype(dtype)


def _string(data: dict, key: str, src: str, default: str | None) -> str | None:
    if key not in data:
        return default
    a = data[key]
    if a.shape != () or a.dtype.kind != "U":
        raise ReaderError(src, f"{key!r} must be a 0-d string array, got {a.dtype} of shape {a.shape}")
    return str(a)


def _json(data: dict, key: str, src: str) -> Any:
    text = _string(data, key, src, None)
    if text is None:
        return None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise ReaderError(src, f"{key!r} is not valid JSON ({exc})") from None


def _to_json(value: Any, what: str) -> str:
    try:
        return json.dumps(value, allow_nan=True)
    except TypeError as exc:
        raise TypeError(f"motion {what} must be JSON-serialisable to save as .npz: {exc}; convert arrays with .tolist()") from None
