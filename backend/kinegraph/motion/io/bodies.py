"""Several tracked people in one file (NTU RGB+D, Azure Kinect): which become motions.

A file gives a list of motions (as UTKinect's labelled take does).  The reader option ``body``
says which bodies:

- ``"main"`` (default): one motion, the main actor.  Among the bodies tracked in at least
  ``MAIN_FRAME_SHARE`` (90 %) of the frames of the longest-tracked body, the one that moves most
  (sum over joints of the standard deviation of its positions).  Kinect's spurious bodies --
  a coat on a chair, a reflection -- are short-lived or still, so frames first and movement
  second; in NTU's two-person actions both people are tracked throughout and the more active
  one is the performer the label describes.  90 % lets a body lost for a few frames still win.
- ``"all"``: one motion per body, named ``"<name>: body <k>"`` in order of first appearance.
- an integer ``k``: the k-th body (0-based, order of first appearance).

``meta["bodies"]`` lists every body (index, tracking id, frames, movement) and the rule used.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from kinegraph.motion.io.errors import ReaderError

#: A body tracked in at least this share of the longest-tracked body's frames may be the main actor.
MAIN_FRAME_SHARE = 0.9


@dataclass
class Track:
    """One tracked body over the file's frames.

    Attributes
    ----------
    body_id : str
        The sensor's tracking id (kept as text: NTU's are 64-bit).
    present : ndarray of shape (F,), bool
        Frames where the body is tracked.
    joints : ndarray of shape (F, J, 3), float64
        Positions (metres, y up); zeros where absent.
    conf : ndarray of shape (F, J), uint8
        0 not tracked, 1 inferred, 2 tracked.
    """

    body_id: str
    present: np.ndarray
    joints: np.ndarray
    conf: np.ndarray

    @classmethod
    def empty(cls, body_id: str, frames: int, joints: int) -> "Track":
        """A body not yet seen in any of ``frames`` frames of ``joints`` joints."""
        return cls(body_id, np.zeros(frames, bool), np.zeros((frames, joints, 3)), np.zeros((frames, joints), np.uint8))

    @property
    def frames(self) -> int:
        return int(self.present.sum())

    @property
    def movement(self) -> float:
        x = self.joints[self.present]
        return float(x.std(axis=0).sum()) if len(x) > 1 else 0.0


def parse_body(value, option: str = "body") -> str | int:
    """``None``/``"main"`` -> "main"; ``"all"``; an integer (or its text) >= 0."""
    if value is None:
        return "main"
    if isinstance(value, bool):
        raise ValueError(f"{option}: expected 'main', 'all' or a body number, got {value!r}")
    if isinstance(value, int):
        k = value
    else:
        v = str(value).strip().lower()
        if v in ("", "main"):
            return "main"
        if v == "all":
            return "all"
        try:
            k = int(v)
        except ValueError:
            raise ValueError(f"{option}: {value!r} is not 'main', 'all' or a body number (0, 1, ...)") from None
    if k < 0:
        raise ValueError(f"{option}: body numbers start at 0, got {k}")
    return k


def choose(tracks: list[Track], body: str | int, source: str) -> tuple[list[int], dict]:
    """Indices into ``tracks`` (in order of first appearance) to read, and the evidence for meta."""
    if not tracks:
        raise ReaderError(source, "no body is tracked in any frame")
    listing = [{"index": k, "id": t.body_id, "frames": t.frames, "movement_m": round(t.movement, 3)} for k, t in enumerate(tracks)]
    if body == "all":
        return list(range(len(tracks))), {"rule": "all", "bodies": listing}
    if isinstance(body, int):
        if body >= len(tracks):
            raise ReaderError(source, f"body: {body} asked for, but the file tracks {len(tracks)} "
                                      f"bod{'y' if len(tracks) == 1 else 'ies'} (0..{len(tracks) - 1})")
        return [body], {"rule": f"body {body}", "bodies": listing}
    most = max(t.frames for t in tracks)
    cands = [k for k, t in enumerate(tracks) if t.frames >= MAIN_FRAME_SHARE * most]
    k = max(cands, key=lambda i: tracks[i].movement)
    rule = (f"main actor: of the bodies tracked in >= {MAIN_FRAME_SHARE:.0%} of the frames of the longest-tracked, "
            f"the one that moves most")
    return [k], {"rule": rule, "bodies": listing}


def spans(tracks: list[Track], picked: list[int]) -> Iterator[tuple[int, Track, int, int]]:
    """Each picked track (index ``k`` into ``tracks``) with the frames ``a`` .. ``b`` - 1 its
    motion holds: from its first to its last tracked frame."""
    for k in picked:
        t = tracks[k]
        idx = np.nonzero(t.present)[0]
        yield k, t, int(idx[0]), int(idx[-1]) + 1


def motion_name(base: str, picked: list[int], body: str | int, k: int) -> str:
    """The name of track ``k``'s motion: the file's name when it is the one body read, else ``"<name>: body <k>"``."""
    return base if len(picked) == 1 and body != "all" else f"{base}: body {k}"
