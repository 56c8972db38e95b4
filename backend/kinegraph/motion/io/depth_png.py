"""The PNG frames of a depth sequence (``depth_sequence``): a folder's ``*.png`` files in natural
name order, their headers checked against the size limits before any is decoded, and one
16-bit greyscale frame read (``read_depth_png``)."""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

import numpy as np

from kinegraph.motion.io import budget
from kinegraph.motion.io.errors import ReaderError


#: PNG modes Pillow uses for 16-bit greyscale images.
_MODES_16 = ("I;16", "I;16B", "I;16L", "I;16N")
#: Most frames accepted in one folder (10 minutes at 30 fps).
MAX_DEPTH_FRAMES = 18_000
#: Most pixels of one depth frame (4096 x 4096; depth cameras give at most about 1024 x 1024).
MAX_FRAME_PIXELS = 4096 * 4096
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: channels per PNG colour type (greyscale, RGB, palette, greyscale + alpha, RGBA)
_PNG_CHANNELS = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}


def png_size(head: bytes, source: str) -> tuple[int, int]:
    """(width, height) from the first 33 bytes of a PNG (signature and IHDR), before decoding it.

    Raises ``ReaderError`` for a file that is no PNG and ``BudgetError`` (413) for a frame of
    more than ``MAX_FRAME_PIXELS`` pixels.
    """
    if len(head) < 33 or not head.startswith(_PNG_SIGNATURE) or head[12:16] != b"IHDR":
        raise ReaderError(source, "not a PNG image (no PNG signature and IHDR header); a depth frame is a 16-bit PNG")
    w, h = int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
    depth, colour = head[24], head[25]
    if colour not in _PNG_CHANNELS or depth not in (1, 2, 4, 8, 16):
        raise ReaderError(source, f"a PNG with a damaged header (bit depth {depth}, colour type {colour})")
    if w * h > MAX_FRAME_PIXELS:
        raise budget.BudgetError(source, f"is {w}x{h} pixels, more than the {MAX_FRAME_PIXELS:,} pixels a depth frame "
                                         f"may have (depth cameras give at most about 1024x1024)")
    return w, h


def depth_bytes(frames: int, w: int, h: int) -> int:
    """Memory ``load_depth_sequence`` takes for ``frames`` frames of ``w`` x ``h`` pixels: the uint16
    frames and their masks held at once, one frame being decoded (Pillow's image and its array, up
    to 4 bytes a pixel each) and the distance maps of up to 30 sampled frames (float64)."""
    return frames * w * h * 3 + 2 * w * h * 4 + min(frames, 30) * w * h * 8


def check_png_heads(heads: list[tuple[str, bytes]], source: str) -> None:
    """Refuse a sequence whose frames (name, first 33 bytes) would decode past the budget."""
    sizes = [png_size(head, f"{source}: {name}" if name != source else source) for name, head in heads]
    if sizes:
        w, h = max(sizes, key=lambda s: s[0] * s[1])
        budget.check(source, f"{len(sizes)} PNG depth frames of {w}x{h} pixels", depth_bytes(len(sizes), w, h))


def _natural_key(p: Path) -> list[Any]:
    return [int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", p.name)]


def png_files(folder: Path) -> tuple[Path, list[Path]]:
    if not folder.exists():
        raise FileNotFoundError(f"{folder}: no such folder")
    if not folder.is_dir():
        raise ReaderError(str(folder), "is not a folder; pass the folder that holds the PNG depth frames")
    pngs = sorted((q for q in folder.iterdir() if q.is_file() and q.suffix.lower() == ".png"), key=_natural_key)
    if not pngs:
        subs = [d for d in folder.iterdir() if d.is_dir() and any(q.suffix.lower() == ".png" for q in d.iterdir())]
        if len(subs) == 1:
            return png_files(subs[0])
        raise ReaderError(str(folder), "holds no .png depth frames; pass the folder of 16-bit PNG frames")
    if len(pngs) > MAX_DEPTH_FRAMES:
        raise ReaderError(str(folder), f"{len(pngs)} PNG frames is more than the limit of {MAX_DEPTH_FRAMES}; split the take")
    return folder, pngs


def read_depth_png(path: str | os.PathLike) -> np.ndarray:
    """One 16-bit greyscale PNG depth frame.

    Returns
    -------
    ndarray of shape (H, W), uint16
        Raw values; 0 means no data.

    Raises
    ------
    ReaderError
        Not a PNG, truncated, or not 16-bit greyscale.
    """
    from PIL import Image, UnidentifiedImageError

    p = Path(path)
    try:
        with open(p, "rb") as fh:
            png_size(fh.read(33), str(p))
        with Image.open(p) as im:
            if im.format != "PNG":
                raise ReaderError(str(p), f"is a {im.format} image, expected a 16-bit greyscale PNG depth frame")
            if im.mode not in _MODES_16 and im.mode != "I":
                raise ReaderError(str(p), f"is a {im.mode} PNG; a depth frame must be 16-bit greyscale "
                                          "(save it with cv2.imwrite of a uint16 array)")
            a = np.array(im)
    except ReaderError:
        raise
    except Image.DecompressionBombError as exc:
        raise budget.BudgetError(str(p), f"refused by the image decoder as a decompression bomb ({exc})") from None
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as exc:
        raise ReaderError(str(p), f"not a readable PNG ({exc}); the file is damaged or of another kind") from None
    if a.ndim != 2:
        raise ReaderError(str(p), f"has shape {a.shape}; a depth frame is a single-channel image")
    if a.dtype != np.uint16:
        if a.min() < 0 or a.max() > 65535:
            raise ReaderError(str(p), "values outside 0..65535: not a 16-bit depth frame")
        a = a.astype(np.uint16)
    return a
