"""Motion readers and the native writer: the only file-system code of the pure core.

Beside the motion readers below: ``graph_json`` (graph.json written and checked),
``result_store`` (a built result's folder: graph.json and graph.npz, the only code that knows its
files, with the atomic writers) and ``viewer_package`` (the tablet's package).

Formats are recognised by content (``detect_format``); the extension is only a hint.
Every reader returns a list of motions (UTKinect cuts one take into one motion per action; NTU
and Azure Kinect give one per chosen body, option ``body``);
bad input raises ``ReaderError`` (a ``ValueError``) naming the file, the line or frame and what
is wrong.  Untracked frames are invalid, never poses at the origin; ``timestamps_us`` start
at 0 and keep the capture's jitter; ``fps`` is the nominal rate.

=================  ==========================================================================
format             reader module
=================  ==========================================================================
kindergator        ``kindergator``  Kinder-Gator CSV, Kinect v1, ~30 fps
msrc12             ``msrc12``       MSRC-12 text, Kinect v1, 30 fps
msr_action3d       ``msr_action3d`` MSR Action3D ``*_skeleton3D.txt``, Kinect v1, 15 fps
utkinect           ``utkinect``     UTKinect ``joints_*.txt`` + ``actionLabel.txt`` (beside, or both in a zip)
bvh                ``bvh``          BVH mocap, file's own joints (``joint_set="bvh"``)
kinect_v2_csv      ``kinect_v2``    Kinect v2 CSV dump, 25 joints with tracking state
ntu                ``ntu``          NTU RGB+D ``.skeleton``, Kinect v2, one motion per chosen body
azure_kinect       ``azure_kinect`` Azure Kinect body tracking JSON, 32 joints, per chosen body
npz                ``npz``          native: every field of ``Motion``
depth_sequence     ``depth_sequence`` folder (or zip) of 16-bit PNG depth frames (``depth_png``, ``depth_fit``)
=================  ==========================================================================
"""

from __future__ import annotations

import os
import shutil
import tempfile
import zipfile
from io import BytesIO
from pathlib import Path, PurePath
from typing import Any

from kinegraph.motion.io import budget
from kinegraph.motion.io.detect import FORMATS, detect_bytes, detect_format, known_formats
from kinegraph.motion.io.errors import ReaderError
from kinegraph.motion.io.npz import load_npz, save_npz
from kinegraph.motion.types import Motion

__all__ = [
    "FORMATS", "ReaderError", "detect_format", "load_motion", "load_motions", "load_motions_bytes",
    "load_npz", "save_npz",
]

_TEXT_READERS = {
    "kindergator": "kinegraph.motion.io.kindergator",
    "msrc12": "kinegraph.motion.io.msrc12",
    "msr_action3d": "kinegraph.motion.io.msr_action3d",
    "utkinect": "kinegraph.motion.io.utkinect",
    "bvh": "kinegraph.motion.io.bvh",
    "kinect_v2_csv": "kinegraph.motion.io.kinect_v2",
    "ntu": "kinegraph.motion.io.ntu",
    "azure_kinect": "kinegraph.motion.io.azure_kinect",
}


def load_motions(path: str | os.PathLike, *, format: str | None = None, name: str | None = None, **opts: Any) -> list[Motion]:
    """Read every motion in a file or folder.

    Parameters
    ----------
    path : path
        A motion file, or a folder (or zip) of 16-bit PNG depth frames.
    format : str, optional
        One of ``FORMATS``; detected from the content when omitted.
    name : str, optional
        Name of the motion (for several motions: a prefix, ``"<name>: <action>"``).
    **opts
        Options of the format's reader: ``fps`` (msr_action3d), ``labels``/``sequence``/
        ``index_hz`` (utkinect; ``labels`` is a path or the text of ``actionLabel.txt``, by
        default the ``actionLabel.txt`` beside the file, ``False`` for the whole take),
        ``unit_scale``/``up`` (bvh), ``unit_scale``/``time_unit`` (kinect_v2_csv), ``body``
        (ntu, azure_kinect), ``fps`` (npz chunks without one), and those of
        ``depth_sequence.load_depth_sequence``.

    Returns
    -------
    motions : list of Motion
        At least one.

    Raises
    ------
    ReaderError
        Unknown format, a file of another kind, or malformed content.
    FileNotFoundError
        ``path`` does not exist.
    """
    p = Path(path)
    if format in (None, "utkinect") and p.is_file():
        with open(p, "rb") as fh:
            is_zip = fh.read(4) == _ZIP_MAGIC
        if is_zip and (take := _labelled_take(p.read_bytes(), str(p))) is not None:
            return _read_labelled_take(take, str(p), name, opts)
    fmt = _check_format(format) or detect_format(p)
    if fmt == "depth_sequence":
        return _depth(p, name, opts)
    if p.is_dir():
        raise ReaderError(str(p), f"is a folder; format {fmt!r} reads a file")
    data = p.read_bytes()
    if fmt == "utkinect":
        opts = _utk_labels(p, opts)
    return _read(data, str(p), fmt, name, opts)


def load_motions_bytes(data: bytes, filename: str, *, format: str | None = None, name: str | None = None, **opts: Any) -> list[Motion]:
    """Read every motion in an uploaded file held in memory.

    Like ``load_motions``; ``filename`` names the upload in messages and gives default names.
    Text formats and npz are read from memory; a zip of depth PNGs goes through a temporary
    folder.  A UTKinect take is cut into its actions when uploaded as a zip of ``joints_*.txt``
    and its ``actionLabel.txt`` (or with ``labels=``, bytes or text); alone it is one motion.
    """
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise TypeError(f"data must be bytes, got {type(data).__name__}")
    data = bytes(data)
    if format in (None, "utkinect") and data.startswith(_ZIP_MAGIC):
        if (take := _labelled_take(data, filename)) is not None:
            return _read_labelled_take(take, filename, name, opts)
    fmt = _check_format(format) or detect_bytes(data, filename)
    if fmt == "depth_sequence":
        return _depth_zip(BytesIO(data), filename, name, opts)
    if fmt == "utkinect":
        opts = _utk_labels(None, opts)
    return _read(data, filename, fmt, name, opts)


def load_motion(path: str | os.PathLike, *, format: str | None = None, name: str | None = None, **opts: Any) -> Motion:
    """Read a file that holds exactly one motion (see ``load_motions``)."""
    motions = load_motions(path, format=format, name=name, **opts)
    if len(motions) != 1:
        raise ReaderError(str(path), f"holds {len(motions)} motions ({', '.join(m.name for m in motions)[:200]}); use load_motions")
    return motions[0]


# ---------------------------------------------------------------------------------------------


def _check_format(fmt: str | None) -> str | None:
    if fmt is not None and fmt not in FORMATS:
        raise ValueError(f"unknown format {fmt!r}; known formats: {known_formats()}")
    return fmt


def _read(data: bytes, source: str, fmt: str, name: str | None, opts: dict[str, Any]) -> list[Motion]:
    import importlib
    import inspect

    read = load_npz if fmt == "npz" else importlib.import_module(_TEXT_READERS[fmt]).read
    accepted = [k for k in inspect.signature(read).parameters if k not in ("data", "path_or_file", "source", "name")]
    unknown = sorted(set(opts) - set(accepted))
    if unknown:
        raise TypeError(f"format {fmt!r} has no option {', '.join(unknown)}; its options: {', '.join(accepted) or 'none'}")
    if fmt == "npz":
        return [load_npz(data, source=source, name=name, **opts)]
    budget.check(source, f"{len(data):,} bytes of {fmt} text", TEXT_BYTES_FACTOR * len(data))
    return read(data, source=source, name=name, **opts)


def _utk_labels(path: Path | None, opts: dict[str, Any]) -> dict[str, Any]:
    """Resolve UTKinect ``labels``: False -> none, None -> the file beside ``path``, a path -> its bytes."""
    from kinegraph.motion.io.utkinect import LABEL_FILE

    labels = opts.get("labels")
    if labels is False:
        return {**opts, "labels": None}
    if labels is None:
        beside = path.with_name(LABEL_FILE) if path is not None else None
        return {**opts, "labels": beside.read_bytes() if beside is not None and beside.is_file() else None}
    if isinstance(labels, (os.PathLike, PurePath)) or (isinstance(labels, str) and "\n" not in labels and Path(labels).is_file()):
        return {**opts, "labels": Path(labels).read_bytes()}
    return opts


_ZIP_MAGIC = b"PK\x03\x04"
_MAX_EXPANSION = 20  # a zip (depth PNGs, a UTKinect take) unpacks to at most this many times its packed size
_SMALL_ZIP = 16 * 1024 * 1024  # ... unless it unpacks to at most this much in all
#: Memory of parsing text per byte of it: the bytes, the decoded text, its lines and the float64
#: table (a number of about ten characters becomes eight bytes), measured at about 3.5.
TEXT_BYTES_FACTOR = 4
_MAX_TAKE_BYTES = 256 * 1024 * 1024  # a joints text file larger than this is not a UTKinect take


def _labelled_take(data: bytes, source: str) -> tuple[bytes, str, bytes] | None:
    """(joints text, its member name, actionLabel.txt) when a zip holds exactly one UTKinect take
    and its labels; None for any other zip (left to the other readers)."""
    from kinegraph.motion.io.utkinect import LABEL_FILE

    try:
        zf = zipfile.ZipFile(BytesIO(data))
    except zipfile.BadZipFile:
        return None
    with zf:
        files = [i for i in zf.infolist() if not i.is_dir()]
        labels = [i for i in files if PurePath(i.filename).name == LABEL_FILE]
        takes = [i for i in files if i not in labels]
        if len(labels) != 1 or len(takes) != 1 or not takes[0].filename.lower().endswith(".txt"):
            return None
        for info in (labels[0], takes[0]):
            if info.file_size > _MAX_TAKE_BYTES:
                raise ReaderError(source, f"member {info.filename!r} is {info.file_size} bytes, too large for a UTKinect take")
        _check_expansion(files, source, "UTKinect joint texts")
        budget.check(source, f"the UTKinect take {takes[0].filename!r} ({takes[0].file_size:,} bytes of text)",
                     TEXT_BYTES_FACTOR * (takes[0].file_size + labels[0].file_size))
        return zf.read(takes[0]), PurePath(takes[0].filename).name, zf.read(labels[0])


def _check_expansion(members: list[zipfile.ZipInfo], source: str, what: str) -> None:
    """Refuse a zip whose entries declare far more bytes than it packs (read from the directory)."""
    packed, unpacked = sum(i.compress_size for i in members), sum(i.file_size for i in members)
    if unpacked > max(_MAX_EXPANSION * packed, _SMALL_ZIP):
        raise budget.BudgetError(source, f"the archive would expand from {packed:,} to {unpacked:,} bytes; {what} do not "
                                         f"compress like that, {_MAX_EXPANSION}:1 at most (a damaged or hostile zip?)")


def _read_labelled_take(take: tuple[bytes, str, bytes], source: str, name: str | None, opts: dict[str, Any]) -> list[Motion]:
    joints, member, labels = take
    if opts.get("labels") is None:
        opts = {**opts, "labels": labels}
    return _read(joints, f"{source}/{member}", "utkinect", name, _utk_labels(None, opts))


def _depth(folder: Path, name: str | None, opts: dict[str, Any]) -> list[Motion]:
    if folder.is_file():  # a zip of PNG frames
        with open(folder, "rb") as fh:
            return _depth_zip(fh, str(folder), name, opts)
    try:
        from kinegraph.motion.io.depth_sequence import load_depth_sequence
    except ImportError as exc:
        raise ReaderError(str(folder), f"the depth-sequence reader is not available ({exc})") from None
    if name is not None:
        opts = {**opts, "name": name}
    result = load_depth_sequence(folder, **opts)
    return list(result) if isinstance(result, (list, tuple)) else [result]


def _depth_zip(fh: Any, source: str, name: str | None, opts: dict[str, Any]) -> list[Motion]:
    """Read a zip of PNG depth frames (and skeleton .txt files) through a temporary folder."""
    with tempfile.TemporaryDirectory(prefix="kinegraph-depth-") as tmp:
        _unzip_pngs(fh, source, Path(tmp))
        try:
            motions = _depth(Path(tmp), name, opts)
        except ValueError as exc:  # name the upload, not the temporary folder (keeping a BudgetError's 413)
            cls = type(exc) if isinstance(exc, ReaderError) else ReaderError
            raise cls(source, str(exc).replace(f"{tmp}/", "").replace(f"{tmp}: ", "").replace(tmp, "")) from None
    fixed = []
    for m in motions:  # names and sources taken from the temporary folder become the upload's
        changes: dict[str, Any] = {}
        if Path(tmp).name in m.name:
            changes["name"] = _stem(source)
        if tmp in m.source or not m.source:
            changes["source"] = source
        fixed.append(m.replace(**changes) if changes else m)
    return fixed


def _unzip_pngs(fh: Any, source: str, dest: Path) -> None:
    """Extract the PNG (and .txt skeleton) members of a zip into ``dest`` (flat, names sanitised)."""
    try:
        zf = zipfile.ZipFile(fh)
    except zipfile.BadZipFile:
        raise ReaderError(source, "a damaged or truncated zip archive") from None
    with zf:
        members = [i for i in zf.infolist() if not i.is_dir()]
        _check_expansion(members, source, "depth PNGs")
        heads = []
        for info in members:
            base = PurePath(info.filename).name
            if not base.lower().endswith((".png", ".txt")):
                raise ReaderError(source, f"member {info.filename!r} is neither a PNG depth frame nor a skeleton .txt")
            if info.file_size > 64 * 1024 * 1024:
                raise ReaderError(source, f"member {info.filename!r} is {info.file_size} bytes, too large for a depth frame")
            if base.lower().endswith(".png"):
                with zf.open(info) as src:
                    heads.append((info.filename, src.read(33)))
        # every frame's size from its IHDR, against the budget, before any pixel is inflated
        from kinegraph.motion.io.depth_png import check_png_heads

        check_png_heads(heads, source)
        for info in members:
            with zf.open(info) as src, open(dest / PurePath(info.filename).name, "wb") as out:
                shutil.copyfileobj(src, out, 1024 * 1024)


def _stem(filename: str) -> str:
    from kinegraph.motion.io.text import stem

    return stem(filename)
