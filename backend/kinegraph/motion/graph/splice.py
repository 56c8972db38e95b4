"""Skeleton splices at junctions (paper 4.3).

A junction (p, q + 1) shows frame p of motion A and then frame q + 1 of motion B (B = A for a
self-loop, with the loop pair (p_loop, q_loop) giving the junction (q_loop, p_loop + 1)). It is
smoothed by replacing the n frames on each side, A[p-n+1 .. p] and B[q+1 .. q+n], with a spline
through the n + 1 frames beyond them on each side, A[p-2n .. p-n] and B[q+n+1 .. q+2n+1], per
joint coordinate, on the time axis of the shown sequence (A[p-k] at t = -k, B[q+1+k] at t = 1+k).

With n = 2: replaced A[p-1], A[p], B[q+1], B[q+2]; spline through A[p-4..p-2] and B[q+3..q+5].

A ``Splice`` records, for each of its 2n frames in shown order, which captured frame
(motion index, frame) it replaces, and the spliced joints in the coordinates of that motion
(a floor-aligned target's frames are mapped back into the target's own coordinates), so that a
player shows them in place of the captured frames while it takes the edge, and so that a cloud
can be deformed from the captured frame's skeleton to the spliced one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from kinegraph.motion.graph.align import Alignment

__all__ = ["Splice", "junction_frames", "junction_ok", "spline_junction", "make_splice"]


@dataclass(frozen=True, eq=False)
class Splice:
    """The spliced frames of one junction.

    Attributes
    ----------
    source, target : int
        Motion indices of A (shown before the junction) and B (after it); equal for a loop.
    from_frame : int
        p: the last frame of A before the junction (a loop's ``end``).
    to_frame : int
        q + 1: the first frame of B after the junction (a loop's ``start``).
    n : int
        Frames replaced on each side.
    replaced : ndarray of shape (2n, 2), int64
        (motion index, frame) of the captured frame each spliced frame replaces, in shown
        order: A[p-n+1], ..., A[p], B[q+1], ..., B[q+n].
    joints : ndarray of shape (2n, J, 3), float32
        Spliced joint positions, each in the coordinates of the motion whose frame it replaces.
    alignment : Alignment or None
        Target-to-source floor transform used when comparing and splicing (None: identity).
    """

    source: int
    target: int
    from_frame: int
    to_frame: int
    n: int
    replaced: np.ndarray
    joints: np.ndarray
    alignment: Alignment | None = None

    @property
    def key(self) -> tuple[int, int, int, int, int]:
        """What determines the splice: (source, target, from_frame, to_frame, n)."""
        return (self.source, self.target, self.from_frame, self.to_frame, self.n)


def junction_frames(from_frame: int, to_frame: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Frame numbers of a junction.

    Returns
    -------
    ctrl_a : (n + 1,) A frames p-2n .. p-n (spline control, before)
    repl_a : (n,)     A frames p-n+1 .. p (replaced)
    repl_b : (n,)     B frames q+1 .. q+n (replaced)
    ctrl_b : (n + 1,) B frames q+n+1 .. q+2n+1 (spline control, after)
    """
    p, q1 = int(from_frame), int(to_frame)
    return (
        np.arange(p - 2 * n, p - n + 1),
        np.arange(p - n + 1, p + 1),
        np.arange(q1, q1 + n),
        np.arange(q1 + n, q1 + 2 * n + 1),
    )


def junction_ok(valid_a: np.ndarray, from_frame: int, valid_b: np.ndarray, to_frame: int, n: int) -> bool:
    """True when every frame the splice reads (A[p-2n..p], B[q+1..q+2n+1]) exists and is valid."""
    p, q1 = int(from_frame), int(to_frame)
    lo_a, hi_b = p - 2 * n, q1 + 2 * n
    if lo_a < 0 or p >= len(valid_a) or q1 < 0 or hi_b >= len(valid_b):
        return False
    return bool(valid_a[lo_a : p + 1].all() and valid_b[q1 : hi_b + 1].all())


def spline_junction(ctrl_before: np.ndarray, ctrl_after: np.ndarray, n: int, kind: str = "cubic") -> np.ndarray:
    """Values at the 2n replaced times of a spline through the control frames.

    Parameters
    ----------
    ctrl_before : ndarray of shape (n + 1, ...)
        Values at t = -2n .. -n.
    ctrl_after : ndarray of shape (n + 1, ...)
        Values at t = n + 1 .. 2n + 1.
    n : int
        Frames replaced on each side (>= 1).
    kind : {"cubic", "linear"}
        Cubic spline (not-a-knot) or piecewise-linear interpolation.

    Returns
    -------
    ndarray of shape (2n, ...)
        Values at t = -n+1 .. n.
    """
    if n < 1:
        raise ValueError("a spline needs n >= 1 replaced frames per side")
    t_ctrl = np.concatenate([np.arange(-2 * n, -n + 1), np.arange(n + 1, 2 * n + 2)]).astype(np.float64)
    t_new = np.arange(-n + 1, n + 1).astype(np.float64)
    y = np.concatenate([ctrl_before, ctrl_after], axis=0).astype(np.float64)
    shape = y.shape[1:]
    flat = y.reshape(len(t_ctrl), -1)
    if kind == "cubic":
        out = CubicSpline(t_ctrl, flat, axis=0)(t_new)
    elif kind == "linear":
        out = np.stack([np.interp(t_new, t_ctrl, flat[:, c]) for c in range(flat.shape[1])], axis=1)
    else:
        raise ValueError(f"spline kind must be 'cubic' or 'linear', got {kind!r}")
    return out.reshape((2 * n,) + shape)


def make_splice(
    source: int,
    A: np.ndarray,
    valid_a: np.ndarray,
    from_frame: int,
    target: int,
    B: np.ndarray,
    valid_b: np.ndarray,
    to_frame: int,
    n: int,
    kind: str = "cubic",
    alignment: Alignment | None = None,
) -> Splice:
    """Splice the junction "A's frame ``from_frame``, then B's frame ``to_frame``".

    Parameters
    ----------
    source, target : int
        Motion indices recorded in the result.
    A, B : ndarray of shape (Fa, J, 3) and (Fb, J, 3)
        Joint positions (not changed).
    valid_a, valid_b : ndarray of bool
        Frames with a skeleton.
    from_frame, to_frame : int
        p and q + 1.
    n : int
        Frames replaced on each side (0: no splice, an empty ``Splice``).
    kind : {"cubic", "linear"}
        Spline kind.
    alignment : Alignment, optional
        Maps B's coordinates into A's; B's frames are aligned before the spline and the spliced
        B frames are mapped back.

    Raises
    ------
    ValueError
        When a frame the splice needs lies outside a motion or has no skeleton.
    """
    if not junction_ok(valid_a, from_frame, valid_b, to_frame, n):
        raise ValueError(
            f"cannot splice the junction (frame {from_frame} -> frame {to_frame}) with n={n}: it needs frames "
            f"{from_frame - 2 * n}..{from_frame} of the source and {to_frame}..{to_frame + 2 * n} of the target, "
            f"all inside the motions ({len(valid_a)} and {len(valid_b)} frames) and tracked; move the edge away "
            "from the ends and from untracked frames"
        )
    J = A.shape[1]
    ca, ra, rb, cb = junction_frames(from_frame, to_frame, n)
    replaced = np.array([(source, f) for f in ra] + [(target, f) for f in rb], dtype=np.int64).reshape(2 * n, 2)
    if n == 0:
        return Splice(source, target, int(from_frame), int(to_frame), 0, replaced, np.zeros((0, J, 3), np.float32), alignment)
    before = np.asarray(A[ca], dtype=np.float64)
    after = np.asarray(B[cb], dtype=np.float64)
    if alignment is not None:
        after = alignment.apply(after).astype(np.float64)
    new = spline_junction(before, after, n, kind)
    if alignment is not None:
        new[n:] = alignment.inverse().apply(new[n:])
    return Splice(source, target, int(from_frame), int(to_frame), n, replaced, new.astype(np.float32), alignment)
