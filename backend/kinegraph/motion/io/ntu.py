"""NTU RGB+D / NTU RGB+D 120 ``.skeleton`` files (Shahroudy et al. 2016; Liu et al. 2019).

Layout (text, one value group per line)::

    <frames>
    per frame:  <bodies>
      per body: <bodyID clippedEdges handLeftConfidence handLeftState handRightConfidence
                 handRightState isRestricted leanX leanY trackingState>      (10 fields)
                <joints = 25>
                25 x <x y z depthX depthY colorX colorY
                      orientationW orientationX orientationY orientationZ trackingState>  (12 fields)

Kinect v2 camera space (metres, y up), 30 fps, joints in the Kinect v2 SDK order; a joint's
``trackingState`` (0 not tracked, 1 inferred, 2 tracked) becomes ``joint_conf``.  Bodies are
told apart by ``bodyID``; option ``body`` chooses which become motions (``bodies.choose``: the
main actor by default).  A body's motion spans its first to last tracked frame; frames in
between where it is not tracked are invalid.
"""

from __future__ import annotations

import numpy as np

from kinegraph.motion.io import bodies as bodies_mod
from kinegraph.motion.io.errors import ReaderError
from kinegraph.motion.io.text import check_frames, decode_text, is_number, stem
from kinegraph.motion.joints import KINECT_V2
from kinegraph.motion.types import Motion

NJ = 25
FPS = 30.0
MAX_BODIES = 6  # Kinect v2 tracks at most six people


def _ints(line: str) -> int | None:
    f = line.split()
    return int(f[0]) if len(f) == 1 and f[0].isdigit() else None


def looks_like(head: str) -> bool:
    """A frame count, a body count (0..6), then -- at the first body -- a 10-field body line,
    the joint count 25 and a 12-field joint line."""
    lines = [ln for ln in head.splitlines() if ln.strip()]
    if len(lines) < 2 or _ints(lines[0]) is None:
        return False
    i = 1
    while i < len(lines) and _ints(lines[i]) == 0:  # frames without a body
        i += 1
    if i + 3 >= len(lines) or not 1 <= (_ints(lines[i]) or 0) <= MAX_BODIES:
        return False
    body, nj, joint = lines[i + 1].split(), lines[i + 2].strip(), lines[i + 3].split()
    return len(body) == 10 and body[0].isdigit() and nj == str(NJ) and len(joint) == 12


class _Cursor:
    def __init__(self, text: str, source: str):
        self.lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines()) if ln.strip()]
        self.i = 0
        self.source = source

    def fields(self, n: int, what: str) -> tuple[list[str], int]:
        if self.i >= len(self.lines):
            raise ReaderError(self.source, f"the file ends where {what} should be — truncated?")
        no, ln = self.lines[self.i]
        self.i += 1
        f = ln.split()
        if len(f) != n:
            raise ReaderError(self.source, f"{len(f)} fields, expected {n} ({what})", line=no)
        return f, no

    def count(self, what: str, lo: int, hi: int) -> int:
        (f,), no = self.fields(1, what)
        if not f.isdigit() or not lo <= int(f) <= hi:
            raise ReaderError(self.source, f"{what} {f!r} is not a whole number in {lo}..{hi}", line=no)
        return int(f)

    def floats(self, n: int, what: str) -> np.ndarray:
        f, no = self.fields(n, what)
        try:
            v = np.array([float(x) for x in f])
        except ValueError:
            bad = next(x for x in f if not is_number(x))
            raise ReaderError(self.source, f"non-numeric value {bad[:40]!r} ({what})", line=no) from None
        if not np.isfinite(v).all():
            raise ReaderError(self.source, f"non-finite value ({what})", line=no)
        return v


def read(data: bytes, *, source: str, name: str | None = None, body=None) -> list[Motion]:
    """Read an NTU RGB+D ``.skeleton`` file.

    Parameters
    ----------
    body : "main", "all" or int, optional
        Which bodies become motions (see ``kinegraph.motion.io.bodies``); the main actor by default.

    Returns
    -------
    motions : list of Motion
        ``joint_set="kinect_v2"``, metres, y up, 30 fps; ``meta["bodies"]`` says which body each
        motion is and why it was chosen.
    """
    choice = bodies_mod.parse_body(body, "body")
    cur = _Cursor(decode_text(data, source), source)
    F = cur.count("the frame count", 0, 10**7)
    check_frames(F, source)
    tracks: dict[str, bodies_mod.Track] = {}
    for f in range(F):
        nb = cur.count(f"the body count of frame {f}", 0, MAX_BODIES)
        for _ in range(nb):
            info, no = cur.fields(10, f"the body line of frame {f}: bodyID and 9 body fields")
            bid = info[0]
            if not bid.isdigit():
                raise ReaderError(source, f"body id {bid!r} is not a whole number", line=no)
            cur.count(f"the joint count of frame {f}", NJ, NJ)
            t = tracks.get(bid)
            if t is None:
                t = tracks[bid] = bodies_mod.Track.empty(bid, F, NJ)
            if t.present[f]:
                raise ReaderError(source, f"body {bid} appears twice in frame {f}", line=no)
            for j in range(NJ):
                v = cur.floats(12, f"joint {KINECT_V2.names[j]} of frame {f}: x y z depthX depthY colorX colorY "
                                   "orientationW X Y Z trackingState")
                t.joints[f, j] = v[:3]
                st = v[11]
                if st not in (0, 1, 2):
                    raise ReaderError(source, f"trackingState {st:g} of joint {KINECT_V2.names[j]} is not 0, 1 or 2",
                                      line=cur.lines[cur.i - 1][0])
                t.conf[f, j] = int(st)
            t.present[f] = bool((t.joints[f] != 0).any())
    if cur.i < len(cur.lines):
        no, ln = cur.lines[cur.i]
        raise ReaderError(source, f"text after the {F} frames the header declares: {ln.strip()[:40]!r}", line=no)
    ordered = sorted(tracks.values(), key=lambda t: int(np.argmax(t.present)) if t.present.any() else F)
    ordered = [t for t in ordered if t.present.any()]
    picked, evidence = bodies_mod.choose(ordered, choice, source)
    base = name or stem(source)
    out = []
    for k, t, a, b in bodies_mod.spans(ordered, picked):
        out.append(Motion.from_joints(
            t.joints[a:b],
            FPS,
            name=bodies_mod.motion_name(base, picked, choice, k),
            valid=t.present[a:b],
            joint_conf=np.where(t.present[a:b, None], t.conf[a:b], 0).astype(np.uint8),
            joint_set="kinect_v2",
            sensor="kinect_v2",
            source=source,
            meta={"format": "ntu", "unit": "m", "unit_inference": {"by": "format: Kinect v2 camera space, metres"},
                  "up_axis": "y", "up_inference": {"by": "format: Kinect v2 camera space is y up"},
                  "body_index": k, "body_id": t.body_id, "first_frame": a, "bodies": evidence},
        ))
    return out
