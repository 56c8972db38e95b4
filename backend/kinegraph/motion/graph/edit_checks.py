"""Checks of hand edits that need only frame counts and the splice width.

``apply_edits`` runs them before touching any motion, and the API runs the same checks before it
queues a re-splice job, so an edit the core would refuse is refused at once (422) instead of
becoming a failed job. Checks that need the frames themselves (untracked frames inside a window)
stay in ``apply_edits``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np


def edit_frame(name: str, v: Any) -> int:
    """``v`` as a frame number; TypeError for anything but a whole number (bools included)."""
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
        raise TypeError(f"{name} must be a whole frame number, got {v!r}")
    return int(v)


def loop_ends(mid: str, spec: Sequence[int] | Mapping[str, int]) -> tuple[int, int]:
    """(start, end) of a loop given as ``{"start", "end"}`` or a pair."""
    if isinstance(spec, Mapping):
        if set(spec) - {"start", "end"} or not {"start", "end"} <= set(spec):
            raise ValueError(f"loop of {mid} must be {{'start': S, 'end': E}}, got keys {sorted(spec)}")
        return edit_frame("loop.start", spec["start"]), edit_frame("loop.end", spec["end"])
    if isinstance(spec, (str, bytes)) or len(spec) != 2:
        raise ValueError(f"loop of {mid} must be (start, end), got {spec!r}")
    return edit_frame("loop.start", spec[0]), edit_frame("loop.end", spec[1])


def check_edits(
    frames: Mapping[str, int],
    n: int,
    *,
    loops: Mapping[str, Sequence[int] | Mapping[str, int] | None] | None = None,
    transitions: Sequence[Mapping[str, Any]] | None = None,
) -> None:
    """Raise for hand edits that cannot be applied whatever the motions hold.

    Parameters
    ----------
    frames : mapping of motion id to frame count
        The graph's motions (graph.json ``motions[].id`` and ``frames``).
    n : int
        Splice half-width (``params.splice.n``).
    loops, transitions
        As in ``apply_edits`` (graph.json semantics).

    Raises
    ------
    ValueError
        Unknown motion id, a frame outside its motion, a loop whose start is not before its end or
        too short for its splice, a transition within a motion to its next frame (a skip must jump) or
        lacking a field.
    TypeError
        A frame number that is not a whole number.
    """
    known = sorted(frames)
    for mid, spec in (loops or {}).items():
        if mid not in frames:
            raise ValueError(f"loops: unknown motion id {mid!r}; the graph has {known}")
        if spec is None:
            continue
        s, e = loop_ends(mid, spec)
        F = int(frames[mid])
        if not (1 <= s < e < F):
            raise ValueError(f"loop of {mid}: need 1 <= start < end <= {F - 1} (the motion has {F} frames), got start={s}, end={e}")
        if e - s + 1 < 2 * n + 2:
            raise ValueError(f"loop of {mid}: {e - s + 1} frames is too short for its splice (n={n}); make it at least {2 * n + 2} frames")
    for j, spec in enumerate(transitions or []):
        if not isinstance(spec, Mapping):
            raise ValueError(f"transition {j} must be an object with from, to, from_frame, to_frame, got {spec!r}")
        missing = {"from", "to", "from_frame", "to_frame"} - set(spec)
        if missing:
            raise ValueError(f"transition {j} lacks {sorted(missing)}; give from, to, from_frame, to_frame")
        for end in ("from", "to"):
            if spec[end] not in frames:
                raise ValueError(f"transition {j}: unknown motion id {spec[end]!r} in {end!r}; the graph has {known}")
        p = edit_frame("from_frame", spec["from_frame"])
        q1 = edit_frame("to_frame", spec["to_frame"])
        if spec["from"] == spec["to"] and q1 == p + 1:
            raise ValueError(f"transition {j} goes from frame {p} of {spec['from']} to the next frame {q1}, which plays anyway; "
                             "a transition within one motion (a skip) must jump")
        Fa, Fb = int(frames[spec["from"]]), int(frames[spec["to"]])
        if not (0 <= p < Fa) or not (1 <= q1 < Fb):
            raise ValueError(f"transition {j} ({spec['from']} -> {spec['to']}): from_frame must be in 0..{Fa - 1} "
                             f"and to_frame in 1..{Fb - 1}, got {p} and {q1}")
