"""Recognise a motion file by its content; the file name is only a hint."""

from __future__ import annotations

import os
import zipfile
from io import BytesIO
from pathlib import Path

from kinegraph.motion.io.errors import ReaderError
from kinegraph.motion.io.text import describe_binary, looks_textual

#: Every format ``load_motions`` reads, with a line on what it is.
FORMATS: dict[str, str] = {
    "kindergator": "Kinder-Gator CSV (Timestamp,HipCenterX,...,User-ID,Action,)",
    "msrc12": "MSRC-12 text, 81 columns per line (t x0 y0 z0 w0 ...)",
    "msr_action3d": "MSR Action3D *_skeleton3D.txt, 20 lines of 'x y z conf' per frame",
    "utkinect": "UTKinect-Action3D joints_*.txt, 61 columns per line (frameIdx x0 y0 z0 ...)",
    "kinect_v2_csv": "Kinect v2 CSV, 101 fields per line (timestamp, then x,y,z,state for 25 joints)",
    "ntu": "NTU RGB+D .skeleton (frame count, then bodies of 25 Kinect v2 joints per frame)",
    "azure_kinect": "Azure Kinect body tracking JSON (frames of bodies with 32 joint_positions)",
    "bvh": "BVH motion capture (HIERARCHY ... MOTION)",
    "npz": "kinegraph native .npz (see kinegraph.motion.io.npz)",
    "depth_sequence": "a folder (or zip) of 16-bit PNG depth frames, optionally with its *_skeleton3D.txt",
}

#: What a file name suggests; used only to explain a refusal (the content decides).
EXTENSION_HINTS = {".bvh": "bvh", ".npz": "npz", ".csv": "kindergator", ".skeleton": "ntu", ".json": "azure_kinect"}

#: Bytes read to sniff a file's kind.
SNIFF_BYTES = 64 * 1024
_PNG = b"\x89PNG\r\n\x1a\n"


def known_formats() -> str:
    return ", ".join(FORMATS)


def detect_format(path: str | os.PathLike) -> str:
    """Name of the format of the file or folder at ``path``, found from its content.

    Returns one of ``FORMATS``.  Raises ``ReaderError`` for anything else, saying what the
    file looks like and listing the known formats; ``FileNotFoundError`` if it does not exist.
    """
    p = Path(path)
    if p.is_dir():
        if is_depth_png_folder(p):
            return "depth_sequence"
        raise ReaderError(str(p), f"a folder without 16-bit PNG depth frames; known formats: {known_formats()}")
    with open(p, "rb") as fh:
        head = fh.read(SNIFF_BYTES)
    if head.startswith(b"PK\x03\x04"):
        with open(p, "rb") as fh:
            return detect_zip(fh, str(p))
    return detect_head(head, str(p))


def detect_bytes(data: bytes, filename: str) -> str:
    """Like ``detect_format`` for a file held in memory (an upload)."""
    if data.startswith(b"PK\x03\x04"):
        return detect_zip(BytesIO(data), filename)
    return detect_head(data[:SNIFF_BYTES], filename)


def detect_zip(fh, source: str) -> str:
    """``npz`` for a zip of .npy arrays, ``depth_sequence`` for a zip of PNG frames (+ .txt skeletons)."""
    try:
        names = [n for n in zipfile.ZipFile(fh).namelist() if not n.endswith("/")]
    except zipfile.BadZipFile:
        raise ReaderError(source, "a damaged or truncated zip archive (an .npz?)") from None
    if names and all(n.endswith(".npy") for n in names):
        return "npz"
    pngs = [n for n in names if n.lower().endswith(".png")]
    if pngs and all(n.lower().endswith((".png", ".txt")) for n in names):
        return "depth_sequence"  # PNG frames, optionally with the capture's skeleton text files
    raise ReaderError(source, f"a zip archive holding neither .npy arrays, PNG frames nor one UTKinect take with its actionLabel.txt; known formats: {known_formats()}")


def detect_head(head: bytes, source: str) -> str:
    """Format of a non-zip file from its first bytes."""
    if not head.strip():
        raise ReaderError(source, "the file is empty")
    if head.startswith(_PNG):
        raise ReaderError(source, "a single PNG image, not a motion; for depth frames pass the folder (or a zip) of PNGs")
    kind = describe_binary(head)
    if kind:
        raise ReaderError(source, f"this is {kind}, not a motion file; known formats: {known_formats()}")
    if b"\x00" in head:
        raise ReaderError(source, f"binary data, not a motion file; known formats: {known_formats()}")
    text = head.decode("utf-8-sig", errors="replace")
    if "\ufffd" in text[:-4]:
        if not looks_textual(head):
            raise ReaderError(source, f"binary data (not UTF-8 text), not a motion file; known formats: {known_formats()}")
        text = head.decode("latin-1")
    from kinegraph.motion.io import azure_kinect, bvh, kinect_v2, kindergator, msr_action3d, msrc12, ntu, utkinect

    # in this order: the first reader that recognises the text names the format
    for fmt, reader in (("bvh", bvh), ("azure_kinect", azure_kinect), ("kinect_v2_csv", kinect_v2), ("ntu", ntu),
                        ("kindergator", kindergator), ("msrc12", msrc12), ("utkinect", utkinect),
                        ("msr_action3d", msr_action3d)):
        if reader.looks_like(text):
            return fmt
    problem = msr_action3d.explain_screen_space(text)
    if problem:
        raise ReaderError(source, problem)
    if Path(source).name == utkinect.LABEL_FILE:
        raise ReaderError(source, f"UTKinect's action labels, not a take: give the joints_*.txt beside it (its labels are read "
                                  f"from here), or zip the two together for an upload")
    first_no, first = next(((i + 1, ln) for i, ln in enumerate(text.splitlines()) if ln.strip()), (1, ""))
    ncols = len(first.replace(",", " ").split())
    hinted = EXTENSION_HINTS.get(Path(source).suffix.lower())
    hint = f"; the name ends in {Path(source).suffix!r} but the content is not {FORMATS[hinted]}" if hinted else ""
    raise ReaderError(
        source,
        f"unknown format (first line has {ncols} field{'' if ncols == 1 else 's'}: {first.strip()[:60]!r}){hint}; "
        f"known formats: {known_formats()}",
        line=first_no,
    )


def is_depth_png_folder(folder: Path) -> bool:
    """True when the folder (or its only sub-folder) holds PNGs, the first 16-bit greyscale."""
    pngs = sorted(q for q in folder.iterdir() if q.suffix.lower() == ".png" and q.is_file())
    if not pngs:
        subs = [q for q in folder.iterdir() if q.is_dir()]
        return len(subs) == 1 and is_depth_png_folder(subs[0])
    with open(pngs[0], "rb") as fh:
        head = fh.read(33)
    return is_16bit_png(head)


def is_16bit_png(head: bytes) -> bool:
    """PNG signature, then an IHDR with bit depth 16 and colour type 0 (greyscale)."""
    return len(head) >= 26 and head.startswith(_PNG) and head[12:16] == b"IHDR" and head[24] == 16 and head[25] == 0

