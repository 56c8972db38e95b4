"""DistPose and DistMotion (DESIGN.md section 4, Eqs. 1-2): exact, blocked and fast.

DistPose(i, j) = sum_k ||x_j^k - x_i^k|| over the joints in ``joint_mask`` (Euclidean, not
squared).  DistMotion(p, q) = (1 / 2N) sum_{i=1-N}^{N} DistPose(A[p+i], B[q+i]).  DistMotion is
defined only where the whole window p+1-N .. p+N lies inside A, q+1-N .. q+N inside B, and every
frame of both windows is valid; everywhere else its value is ``+inf``.

The fast functions here use the diagonal structure of Eq. 2: DistMotion(p, q) and
DistMotion(p-1, q-1) share all but two DistPose terms, so each needed DistPose pair is computed
once and the window sums run along diagonals (a running sum in float64); their numba kernels are
``distance_kernels``, their input checks ``distance_inputs`` (with ``window_valid``).
``distance_reference.dist_motion_reference`` is the plain numpy form of Eq. 2, kept for tests and
as the benchmark's reference; ``distance_minima`` finds the local minima of the surface.

All functions take arrays and return new arrays; no input is ever modified.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from kinegraph.motion.graph.distance_inputs import check_joints, check_mask, check_N, check_range, check_valid
from kinegraph.motion.graph.distance_kernels import Prepared, band_rows

__all__ = [
    "dist_pose",
    "dist_motion",
    "dist_motion_band",
    "dist_motion_blocks",
]


def dist_pose(a, b, joint_mask=None) -> np.ndarray:
    """DistPose (Eq. 1): sum over joints of the Euclidean distance between two poses.

    Parameters
    ----------
    a, b : array_like of shape (..., J, 3)
        Poses; leading axes broadcast against each other.
    joint_mask : ndarray of shape (J,), bool, optional
        Joints to include (present in both poses); None = all.

    Returns
    -------
    ndarray of shape broadcast(a.shape[:-2], b.shape[:-2]), float64
        Metres summed over joints.
    """
    a = np.asarray(a)
    b = np.asarray(b)
    for x, name in ((a, "a"), (b, "b")):
        if x.ndim < 2 or x.shape[-1] != 3:
            raise ValueError(f"{name} must have shape (..., J, 3), got {x.shape}")
    if a.shape[-2] != b.shape[-2]:
        raise ValueError(f"a has {a.shape[-2]} joints but b has {b.shape[-2]}; pass poses of one joint set")
    mask = check_mask(joint_mask, a.shape[-2])
    if mask is not None:
        a = a[..., mask, :]
        b = b[..., mask, :]
    d = b.astype(np.float64) - a.astype(np.float64)
    if not np.isfinite(d).all():
        raise ValueError("a or b holds NaN or infinite coordinates; leave untracked poses out (Motion.valid)")
    return np.sqrt((d * d).sum(axis=-1)).sum(axis=-1)


def dist_motion(A, valid_a, B, valid_b, N, joint_mask=None, *, rows=None, cols=None) -> np.ndarray:
    """DistMotion (Eq. 2) for a block of frame pairs, fast and exact (numba, all threads).

    Each DistPose pair the block needs is computed once; window sums run along diagonals in
    float64.  Agrees with ``dist_motion_reference`` to about 1e-7 relative.

    Parameters
    ----------
    A : array_like of shape (Fa, J, 3)
        Joints of motion A (metres).
    valid_a : array_like of shape (Fa,), bool, or None (all valid)
    B : array_like of shape (Fb, J, 3)
        Joints of motion B; may be A itself.
    valid_b : array_like of shape (Fb,), bool, or None
    N : int
        Window half-width, >= 1.
    joint_mask : ndarray of shape (J,), bool, optional
        Joints present in both motions; None = all.
    rows, cols : (start, stop), optional
        Frames of A (rows) and of B (cols) of the block; default everything.

    Returns
    -------
    ndarray of shape (r1 - r0, c1 - c0), float32
        ``out[i, j]`` = DistMotion(r0 + i, c0 + j); ``inf`` where undefined.
    """
    pre, (a0, b0), (r0, r1), (c0, c1) = prepared_window(A, valid_a, B, valid_b, N, joint_mask, rows, cols, 0)
    return pre.block(r0 - a0, r1 - a0, c0 - b0, c1 - b0)


def prepared_window(A, valid_a, B, valid_b, N, joint_mask, rows, cols, halo: int):
    """Prepare only the frames that rows x cols (grown by ``halo``) and their windows touch,
    so a small block of a long motion costs little.  Returns the prepared pair, the first
    frames (a0, b0) it holds, and the checked rows and cols."""
    N = check_N(N)
    A = check_joints(A, "A")
    B = check_joints(B, "B")
    r0, r1 = check_range(rows, A.shape[0], "rows")
    c0, c1 = check_range(cols, B.shape[0], "cols")
    va = check_valid(valid_a, A.shape[0], "valid_a")
    vb = check_valid(valid_b, B.shape[0], "valid_b")
    a0, a1 = max(0, r0 - halo - N + 1), min(A.shape[0], r1 + halo + N)
    b0, b1 = max(0, c0 - halo - N + 1), min(B.shape[0], c1 + halo + N)
    pre = Prepared(A[a0:a1], va[a0:a1], B[b0:b1], vb[b0:b1], N, joint_mask, first=(a0, b0))
    return pre, (a0, b0), (r0, r1), (c0, c1)


def dist_motion_blocks(
    A, valid_a, B, valid_b, N, joint_mask=None, *, block: int = 2048
) -> Iterator[tuple[int, int, np.ndarray]]:
    """The all-pairs DistMotion matrix in blocks, so it is never held whole.

    Yields
    ------
    r0, c0 : int
        First frame of A (row) and of B (column) of the block.
    block_array : ndarray of shape (<= block, <= block), float32
        ``block_array[i, j]`` = DistMotion(r0 + i, c0 + j); ``inf`` where undefined.

    Blocks come in row-major order.  Inputs are checked when the iterator is created.
    """
    if isinstance(block, bool) or not isinstance(block, (int, np.integer)) or block < 1:
        raise ValueError(f"block must be a positive integer (frames per block side), got {block!r}")
    pre = Prepared(A, valid_a, B, valid_b, N, joint_mask)
    return _iter_blocks(pre, int(block))


def _iter_blocks(pre: Prepared, block: int):
    for r0 in range(0, pre.Fa, block):
        r1 = min(r0 + block, pre.Fa)
        for c0 in range(0, pre.Fb, block):
            yield r0, c0, pre.block(r0, r1, c0, min(c0 + block, pre.Fb))


def check_lags(min_lag, max_lag) -> tuple[int, int]:
    for v, name in ((min_lag, "min_lag"), (max_lag, "max_lag")):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
            raise TypeError(f"{name} must be an integer number of frames, got {v!r}")
    if min_lag > max_lag:
        raise ValueError(f"min_lag={min_lag} must be <= max_lag={max_lag}")
    return int(min_lag), int(max_lag)


def dist_motion_band(A, valid_a, N, joint_mask=None, *, min_lag: int, max_lag: int) -> np.ndarray:
    """DistMotion of one motion against itself along the lags min_lag .. max_lag.

    Memory and time are linear in F (an hour, 108,000 frames x 300 lags, is 130 MB of output),
    for self-loop search in long motions.

    Parameters
    ----------
    A : array_like of shape (F, J, 3)
    valid_a : array_like of shape (F,), bool, or None (all valid)
    N : int
        Window half-width, >= 1.
    joint_mask : ndarray of shape (J,), bool, optional
    min_lag, max_lag : int
        Lags q - p, inclusive; usually 1 <= min_lag (negative lags are allowed).

    Returns
    -------
    ndarray of shape (F, max_lag - min_lag + 1), float32
        ``D[p, l]`` = DistMotion(p, p + min_lag + l); ``inf`` where undefined (including where
        p + lag is outside the motion).
    """
    pre = Prepared(A, valid_a, None, None, N, joint_mask, same=True)
    lo, hi = check_lags(min_lag, max_lag)
    return band_rows(pre, lo, hi, 0, pre.Fa)
