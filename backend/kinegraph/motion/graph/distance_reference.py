"""DistMotion (DESIGN.md section 4, Eq. 2) in plain vectorised numpy: the reference the fast kernels are tested against.

``dist_motion_reference`` adds, for each window offset, the all-pairs DistPose of the shifted
frames (``add_pose_distances``, in row blocks); 2N DistPose per entry, obviously correct and
slow. Kept for tests and as the benchmark's reference.
"""

from __future__ import annotations

import numpy as np

from kinegraph.motion.graph.distance_inputs import prepare_pair, window_valid, zeroed

__all__ = ["add_pose_distances", "dist_motion_reference"]


#: Rows of the reference implementation processed at once (bounds its temporary arrays).
_REF_ROW_BLOCK = 16


def add_pose_distances(out: np.ndarray, a: np.ndarray, b: np.ndarray, s: int, dd: np.ndarray, q2: np.ndarray) -> None:
    """Add DistPose of rows ``s .. s+n`` of ``a`` against every column of ``b`` to ``out`` (plain numpy).

    Parameters
    ----------
    out : ndarray of shape (n, Fb)
        Accumulator, written in place (this is a kernel helper of the references, not an operation).
    a : ndarray of shape (J, 3, Fa)
        Joints of the row frames, coordinate-major so each joint coordinate is a contiguous row.
    b : ndarray of shape (J, 3, Fb)
        Joints of the column frames.
    s : int
        First row frame.
    dd, q2 : ndarray of shape (n, Fb)
        Scratch buffers.
    """
    n = out.shape[0]
    for k in range(a.shape[0]):
        # q2 = ||x_q^k - x_p^k||^2 for the block's rows p and all columns q
        np.subtract(b[k, 0, None, :], a[k, 0, s : s + n, None], out=dd)
        np.multiply(dd, dd, out=q2)
        for c in (1, 2):
            np.subtract(b[k, c, None, :], a[k, c, s : s + n, None], out=dd)
            dd *= dd
            q2 += dd
        out += np.sqrt(q2, out=q2)


def dist_motion_reference(A, valid_a, B, valid_b, N, joint_mask=None) -> np.ndarray:
    """DistMotion (Eq. 2) of all frame pairs, in plain vectorised numpy (no numba).

    For each window offset i = 1-N .. N, the all-pairs DistPose of the shifted frames is added,
    in row blocks; then divided by 2N.  Obviously correct and slow: 2N DistPose per entry.

    Parameters
    ----------
    A : array_like of shape (Fa, J, 3)
    valid_a : array_like of shape (Fa,), bool, or None (all valid)
    B : array_like of shape (Fb, J, 3)
    valid_b : array_like of shape (Fb,), bool, or None
    N : int
        Window half-width, >= 1.
    joint_mask : ndarray of shape (J,), bool, optional

    Returns
    -------
    ndarray of shape (Fa, Fb), float64
        DistMotion in metres summed over joints; ``inf`` where undefined.
    """
    XA, va, XB, vb, N = prepare_pair(A, valid_a, B, valid_b, N, joint_mask)
    XA = zeroed(XA, va, np.float64)
    XB = zeroed(XB, vb, np.float64)
    P = np.flatnonzero(window_valid(va, N))
    Q = np.flatnonzero(window_valid(vb, N))
    out = np.full((XA.shape[0], XB.shape[0]), np.inf)
    if P.size == 0 or Q.size == 0:
        return out
    acc = np.zeros((P.size, Q.size))
    nb = _REF_ROW_BLOCK
    d = np.empty((nb, Q.size))
    sq = np.empty((nb, Q.size))
    for i in range(1 - N, N + 1):
        a = XA[P + i].transpose(1, 2, 0).copy()  # (J, 3, nP): frames p + i
        b = XB[Q + i].transpose(1, 2, 0).copy()  # (J, 3, nQ): frames q + i
        for s in range(0, P.size, nb):
            n = min(nb, P.size - s)
            add_pose_distances(acc[s : s + n], a, b, s, d[:n], sq[:n])
    out[np.ix_(P, Q)] = acc / (2 * N)
    return out
