"""DistPose and DistMotion (DESIGN.md section 4, Eqs. 1-2): exact kernels, blocked and fast.

DistPose(i, j) = sum_k ||x_j^k - x_i^k|| over the joints in ``joint_mask`` (Euclidean, not
squared).  DistMotion(p, q) = (1 / 2N) sum_{i=1-N}^{N} DistPose(A[p+i], B[q+i]).  DistMotion is
defined only where the whole window p+1-N .. p+N lies inside A, q+1-N .. q+N inside B, and every
frame of both windows is valid; everywhere else its value is ``+inf``.

The fast kernels use the diagonal structure of Eq. 2: DistMotion(p, q) and DistMotion(p-1, q-1)
share all but two DistPose terms, so each needed DistPose pair is computed once and the window
sums run along diagonals (a running sum in float64).  ``dist_motion_reference`` is the plain
numpy form of Eq. 2, kept for tests and as the benchmark's reference.

All functions take arrays and return new arrays; no input is ever modified.
"""

from __future__ import annotations

from collections.abc import Iterator

import numba
import numpy as np

__all__ = [
    "dist_pose",
    "window_valid",
    "dist_motion_reference",
    "dist_motion",
    "dist_motion_band",
    "dist_motion_blocks",
    "local_minima_2d",
    "local_minima_band",
]

#: Column tile width of the fast all-pairs kernel (frames); keeps a tile's data in cache.
_COL_TILE = 1024
#: Rows of the reference implementation processed at once (bounds its temporary arrays).
_REF_ROW_BLOCK = 16


# ---------------------------------------------------------------------------- validation
def _check_N(N: int) -> int:
    if isinstance(N, bool) or not isinstance(N, (int, np.integer)):
        raise TypeError(f"N (window half-width) must be an integer, got {type(N).__name__}")
    if N < 1:
        raise ValueError(f"N (window half-width) must be >= 1, got {N}; the window of frame p is p+1-N .. p+N")
    return int(N)


def _check_joints(A, name: str) -> np.ndarray:
    A = np.asarray(A)
    if A.dtype.kind not in "fiu":
        raise TypeError(f"{name} must hold real numbers, got dtype {A.dtype}")
    if A.ndim != 3 or A.shape[2] != 3:
        raise ValueError(f"{name} must have shape (F, J, 3), got {A.shape}; pass motion.joints")
    if A.shape[1] == 0:
        raise ValueError(f"{name} has no joints (shape {A.shape})")
    return A


def _check_valid(valid, F: int, name: str) -> np.ndarray:
    if valid is None:
        return np.ones(F, dtype=bool)
    v = np.asarray(valid)
    if v.shape != (F,):
        raise ValueError(f"{name} must have shape ({F},) to match the frames, got {v.shape}")
    if v.dtype != bool:
        if v.dtype.kind not in "iu" or not np.isin(v, (0, 1)).all():
            raise TypeError(f"{name} must be a bool array (True = frame has a skeleton), got dtype {v.dtype}")
        v = v.astype(bool)
    return v


def _check_mask(joint_mask, J: int) -> np.ndarray | None:
    if joint_mask is None:
        return None
    m = np.asarray(joint_mask)
    if m.shape != (J,) or m.dtype != bool:
        raise ValueError(
            f"joint_mask must be a bool array of shape ({J},) (joints present in both motions), "
            f"got shape {m.shape} dtype {m.dtype}"
        )
    if not m.any():
        raise ValueError("joint_mask selects no joint; at least one joint must be present in both motions")
    return m


def _prepare(A, valid, joint_mask, name: str, first: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The masked joints (a view when no mask) and the valid flags, checked.

    ``first`` is the frame number of ``A[0]`` in the caller's motion (for messages).

    Raises ``ValueError`` when a valid frame holds NaN or infinite coordinates.
    """
    A = _check_joints(A, name)
    v = _check_valid(valid, A.shape[0], f"valid_{name.lower()}")
    X = A if joint_mask is None else A[:, joint_mask]
    finite = np.isfinite(X).all(axis=(1, 2))
    bad = np.flatnonzero(v & ~finite)
    if bad.size:
        raise ValueError(
            f"{name} has NaN or infinite coordinates in valid frame(s) {(bad[:5] + first).tolist()}"
            f"{' ...' if bad.size > 5 else ''}; mark those frames invalid or repair them first"
        )
    return X, v


def _zeroed(X: np.ndarray, v: np.ndarray, dtype, centre=0.0) -> np.ndarray:
    """New array ``X - centre`` in ``dtype`` (subtracted in float64) with invalid frames zero."""
    out = np.empty(X.shape, dtype=dtype)
    np.subtract(X, np.asarray(centre, dtype=np.float64), out=out, casting="unsafe")
    out[~v] = 0
    return out


def _prepare_pair(A, valid_a, B, valid_b, N, joint_mask, first=(0, 0)):
    N = _check_N(N)
    A = _check_joints(A, "A")
    B = _check_joints(B, "B")
    if A.shape[1] != B.shape[1]:
        raise ValueError(
            f"A has {A.shape[1]} joints but B has {B.shape[1]}; map both to one joint set "
            "(kinegraph.motion.joints) and pass joint_mask for the joints present in both"
        )
    mask = _check_mask(joint_mask, A.shape[1])
    XA, va = _prepare(A, valid_a, mask, "A", first[0])
    XB, vb = _prepare(B, valid_b, mask, "B", first[1])
    return XA, va, XB, vb, N


def _check_range(r, F: int, name: str) -> tuple[int, int]:
    if r is None:
        return 0, F
    try:
        r0, r1 = (int(x) for x in r)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a pair (start, stop) of frame indices, got {r!r}") from None
    if not 0 <= r0 <= r1 <= F:
        raise ValueError(f"{name}={r!r} must satisfy 0 <= start <= stop <= {F} (frames of the motion)")
    return r0, r1


# ---------------------------------------------------------------------------- Eq. 1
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
    mask = _check_mask(joint_mask, a.shape[-2])
    if mask is not None:
        a = a[..., mask, :]
        b = b[..., mask, :]
    d = b.astype(np.float64) - a.astype(np.float64)
    if not np.isfinite(d).all():
        raise ValueError("a or b holds NaN or infinite coordinates; leave untracked poses out (Motion.valid)")
    return np.sqrt((d * d).sum(axis=-1)).sum(axis=-1)


def window_valid(valid, N: int) -> np.ndarray:
    """Frames whose whole DistMotion window p+1-N .. p+N is inside the motion and valid.

    Parameters
    ----------
    valid : array_like of shape (F,), bool
        Per-frame validity.
    N : int
        Window half-width, >= 1.

    Returns
    -------
    ndarray of shape (F,), bool
    """
    N = _check_N(N)
    v = np.asarray(valid)
    if v.ndim != 1:
        raise ValueError(f"valid must have shape (F,), got {v.shape}")
    v = _check_valid(v, v.shape[0], "valid")
    F = v.shape[0]
    out = np.zeros(F, dtype=bool)
    if F < 2 * N:
        return out
    bad = np.concatenate(([0], np.cumsum(~v)))
    p = np.arange(N - 1, F - N)
    out[p] = (bad[p + N + 1] - bad[p + 1 - N]) == 0
    return out


# ---------------------------------------------------------------------------- Eq. 2, reference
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
    XA, va, XB, vb, N = _prepare_pair(A, valid_a, B, valid_b, N, joint_mask)
    XA = _zeroed(XA, va, np.float64)
    XB = _zeroed(XB, vb, np.float64)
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


# ---------------------------------------------------------------------------- numba kernels
@numba.njit(cache=True, nogil=True, fastmath=False)
def _pose_row(XA, t, BT, u0, width, out):
    """out[j] = DistPose(A[t], B[u0 + j]) for j < width; 0 where t or u0 + j is outside."""
    for j in range(width):
        out[j] = 0.0
    Fa = XA.shape[0]
    Fb = BT.shape[2]
    if t < 0 or t >= Fa:
        return
    jlo = max(0, -u0)
    jhi = min(width, Fb - u0)
    n = jhi - jlo
    if n <= 0:
        return
    o = out[jlo:jhi]
    J = XA.shape[1]
    for k in range(J):
        ax = XA[t, k, 0]
        ay = XA[t, k, 1]
        az = XA[t, k, 2]
        bx = BT[k, 0, u0 + jlo : u0 + jhi]
        by = BT[k, 1, u0 + jlo : u0 + jhi]
        bz = BT[k, 2, u0 + jlo : u0 + jhi]
        for j in range(n):
            dx = bx[j] - ax
            dy = by[j] - ay
            dz = bz[j] - az
            o[j] += np.sqrt(dx * dx + dy * dy + dz * dz)


@numba.njit(cache=True, parallel=True, fastmath=False)
def _block_kernel(XA, BT, wa, wb, N, r0, c0, items, out):
    """DistMotion for the work items (p0, p1, q0, q1) into out[p - r0, q - c0] (float32).

    Per item, rows are swept top to bottom; S[q] holds the window sum of (p, q) and follows
    W(p, q) = W(p-1, q-1) + DistPose(p+N, q+N) - DistPose(p-N, q-N).  DistPose rows p-N .. p+N
    over columns q0+1-N .. q1+N-1 are kept in a ring of 2N+1 rows, each computed once.
    """
    M = 2 * N + 1
    inv = 1.0 / (2 * N)
    for it in numba.prange(items.shape[0]):
        p0 = items[it, 0]
        p1 = items[it, 1]
        q0 = items[it, 2]
        q1 = items[it, 3]
        C = q1 - q0
        W = C + 2 * N - 1
        u_lo = q0 - N + 1
        ring = np.empty((M, W), dtype=np.float32)
        S = np.empty(C)
        S2 = np.empty(C)
        base = p0 - N  # ring slot of DistPose row t is (t - base) % M
        for t in range(p0 + 1 - N, p0 + N + 1):
            _pose_row(XA, t, BT, u_lo, W, ring[(t - base) % M])
        for p in range(p0, p1):
            if p > p0:
                t = p + N
                _pose_row(XA, t, BT, u_lo, W, ring[(t - base) % M])
                add = ring[(p + N - base) % M]
                sub = ring[(p - N - base) % M]
                # S2[q] = S[q-1] + add[q + N - u_lo] - sub[q - N - u_lo], local index c = q - q0
                for c in range(1, C):
                    S2[c] = S[c - 1] + add[c + 2 * N - 1] - sub[c - 1]
            # the column entering at the left edge (and every column on the first row): full sum
            cstop = C if p == p0 else 1
            for c in range(cstop):
                s = 0.0
                for i in range(1 - N, N + 1):
                    s += ring[(p + i - base) % M][c + i + N - 1]
                S2[c] = s
            S, S2 = S2, S
            row = out[p - r0]
            okp = wa[p]
            for c in range(C):
                q = q0 + c
                if okp and wb[q]:
                    row[q - c0] = S[c] * inv
                else:
                    row[q - c0] = np.inf


@numba.njit(cache=True, parallel=True, fastmath=False)
def _band_kernel(XA, AT, wv, N, lag0, chunks, out):
    """out[p - chunks[0,0], l] = DistMotion(p, p + lag0 + l) within one motion (float32).

    Each column is one diagonal, so the running window sums need no shifting:
    S[l] += DistPose(p+N, p+N+lag) - DistPose(p-N, p-N+lag).
    """
    F = XA.shape[0]
    L = out.shape[1]
    M = 2 * N + 1
    inv = 1.0 / (2 * N)
    o0 = chunks[0, 0]
    for it in numba.prange(chunks.shape[0]):
        p0 = chunks[it, 0]
        p1 = chunks[it, 1]
        ring = np.empty((M, L), dtype=np.float32)
        S = np.zeros(L)
        base = p0 - N
        for t in range(p0 + 1 - N, p0 + N + 1):
            r = ring[(t - base) % M]
            _pose_row(XA, t, AT, t + lag0, L, r)
            for l in range(L):
                S[l] += r[l]
        for p in range(p0, p1):
            if p > p0:
                t = p + N
                add = ring[(t - base) % M]
                _pose_row(XA, t, AT, t + lag0, L, add)
                sub = ring[(p - N - base) % M]
                for l in range(L):
                    S[l] += add[l] - sub[l]
            row = out[p - o0]
            okp = wv[p]
            for l in range(L):
                q = p + lag0 + l
                if okp and q >= 0 and q < F and wv[q]:
                    row[l] = S[l] * inv
                else:
                    row[l] = np.inf


def _split(lo: int, hi: int, parts: int) -> list[tuple[int, int]]:
    n = hi - lo
    parts = max(1, min(parts, n))
    return [(lo + n * i // parts, lo + n * (i + 1) // parts) for i in range(parts)]


def _row_parts(R: int) -> int:
    """Row chunks per block: enough to feed every thread, few enough that the 2N-row start-up
    of each chunk stays small."""
    threads = numba.get_num_threads()
    return max(threads, min(4 * threads, R // 256))


class _Prepared:
    """Checked, masked, centred float32 copies of two motions in the layouts the kernels read."""

    def __init__(self, A, valid_a, B, valid_b, N, joint_mask, same: bool = False, first=(0, 0)):
        if same:
            N = _check_N(N)
            A = _check_joints(A, "A")
            mask = _check_mask(joint_mask, A.shape[1])
            XA, va = _prepare(A, valid_a, mask, "A")
            XB, vb = XA, va
        else:
            XA, va, XB, vb, N = _prepare_pair(A, valid_a, B, valid_b, N, joint_mask, first)
        self.N = N
        # Distances do not change under a common translation; centring both motions on A's
        # mean keeps coordinates near 0 so that float32 DistPose terms lose nothing that
        # matters (about 1e-7 relative; window sums are float64).
        nva = int(va.sum())
        centre = XA.sum(axis=(0, 1), where=va[:, None, None], dtype=np.float64) / max(1, nva * XA.shape[1])
        self.XA = _zeroed(XA, va, np.float32, centre)  # (Fa, J, 3)
        XB = self.XA if same else _zeroed(XB, vb, np.float32, centre)
        self.BT = np.ascontiguousarray(XB.transpose(1, 2, 0))  # (J, 3, Fb)
        self.wa = window_valid(va, N)
        self.wb = window_valid(vb, N)
        self.Fa = XA.shape[0]
        self.Fb = XB.shape[0]

    def block(self, r0: int, r1: int, c0: int, c1: int) -> np.ndarray:
        out = np.empty((r1 - r0, c1 - c0), dtype=np.float32)
        if out.size == 0:
            return out
        items = [
            (p0, p1, q0, q1)
            for q0, q1 in _split(c0, c1, -(-(c1 - c0) // _COL_TILE))
            for p0, p1 in _split(r0, r1, _row_parts(r1 - r0))
        ]
        with numba.parallel_chunksize(1):  # hand out work items one at a time: threads stay busy
            _block_kernel(self.XA, self.BT, self.wa, self.wb, self.N, r0, c0, np.asarray(items, dtype=np.int64), out)
        return out


# ---------------------------------------------------------------------------- Eq. 2, fast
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
    pre, (a0, b0), (r0, r1), (c0, c1) = _prepared_window(A, valid_a, B, valid_b, N, joint_mask, rows, cols, 0)
    return pre.block(r0 - a0, r1 - a0, c0 - b0, c1 - b0)


def _prepared_window(A, valid_a, B, valid_b, N, joint_mask, rows, cols, halo: int):
    """Prepare only the frames that rows x cols (grown by ``halo``) and their windows touch,
    so a small block of a long motion costs little.  Returns the prepared pair, the first
    frames (a0, b0) it holds, and the checked rows and cols."""
    N = _check_N(N)
    A = _check_joints(A, "A")
    B = _check_joints(B, "B")
    r0, r1 = _check_range(rows, A.shape[0], "rows")
    c0, c1 = _check_range(cols, B.shape[0], "cols")
    va = _check_valid(valid_a, A.shape[0], "valid_a")
    vb = _check_valid(valid_b, B.shape[0], "valid_b")
    a0, a1 = max(0, r0 - halo - N + 1), min(A.shape[0], r1 + halo + N)
    b0, b1 = max(0, c0 - halo - N + 1), min(B.shape[0], c1 + halo + N)
    pre = _Prepared(A[a0:a1], va[a0:a1], B[b0:b1], vb[b0:b1], N, joint_mask, first=(a0, b0))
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
    pre = _Prepared(A, valid_a, B, valid_b, N, joint_mask)
    return _iter_blocks(pre, int(block))


def _iter_blocks(pre: _Prepared, block: int):
    for r0 in range(0, pre.Fa, block):
        r1 = min(r0 + block, pre.Fa)
        for c0 in range(0, pre.Fb, block):
            yield r0, c0, pre.block(r0, r1, c0, min(c0 + block, pre.Fb))


def _check_lags(min_lag, max_lag) -> tuple[int, int]:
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
    pre = _Prepared(A, valid_a, None, None, N, joint_mask, same=True)
    lo, hi = _check_lags(min_lag, max_lag)
    return _band_rows(pre, lo, hi, 0, pre.Fa)


def _band_rows(pre: _Prepared, lo: int, hi: int, p0: int, p1: int) -> np.ndarray:
    out = np.empty((p1 - p0, hi - lo + 1), dtype=np.float32)
    if out.size == 0:
        return out
    chunks = np.asarray(_split(p0, p1, _row_parts(p1 - p0)), dtype=np.int64)
    with numba.parallel_chunksize(1):
        _band_kernel(pre.XA, pre.BT, pre.wa, pre.N, lo, chunks, out)
    return out


# ---------------------------------------------------------------------------- local minima
# Neighbours of (p, q) in the (p, q) plane, as (dp, dq, strict).  Ties are broken by raster
# order: a frame pair must be strictly below the neighbours that come before it and not above
# those after it, so a flat valley yields one minimum per connected run rather than all of it.
_NEIGHBOURS = tuple(
    (dp, dq, (dp, dq) < (0, 0)) for dp in (-1, 0, 1) for dq in (-1, 0, 1) if (dp, dq) != (0, 0)
)


def _minima_mask(H: np.ndarray, hr: int, hc: int, offsets) -> np.ndarray:
    """Local minima of the centre of H (halo hr rows, hc columns; inf = undefined)."""
    R = H.shape[0] - 2 * hr
    C = H.shape[1] - 2 * hc
    c = H[hr : hr + R, hc : hc + C]
    m = np.isfinite(c)
    for di, dj, strict in offsets:
        nb = H[hr + di : hr + di + R, hc + dj : hc + dj + C]
        m &= (c < nb) if strict else (c <= nb)
    return m


@numba.njit(cache=True)
def _suppress(p, q, radius):
    """Greedy non-maximum suppression in the order given (best first): keep a point unless a
    kept one lies within ``radius`` frames in both p and q.  Cells of side radius + 1 hold at
    most one kept point each, so only the 3 x 3 cells around a point need checking."""
    n = p.shape[0]
    keep = np.zeros(n, dtype=np.bool_)
    s = radius + 1
    cells = dict()
    cells[np.int64(-1 << 62)] = np.int64(0)  # fixes the key/value types for numba
    for i in range(n):
        ci = p[i] // s
        cj = q[i] // s
        ok = True
        for a in range(ci - 1, ci + 2):
            for b in range(cj - 1, cj + 2):
                key = a * np.int64(1 << 31) + b
                if key in cells:
                    k = cells[key]
                    if abs(p[k] - p[i]) <= radius and abs(q[k] - q[i]) <= radius:
                        ok = False
        if ok:
            keep[i] = True
            cells[ci * np.int64(1 << 31) + cj] = np.int64(i)
    return keep


def _finish(ps: list, qs: list, cs: list, radius: int):
    p = np.concatenate(ps) if ps else np.zeros(0, np.int64)
    q = np.concatenate(qs) if qs else np.zeros(0, np.int64)
    c = np.concatenate(cs) if cs else np.zeros(0, np.float32)
    order = np.lexsort((q, p, c))  # by cost, then p, then q: deterministic
    p, q, c = p[order], q[order], c[order]
    if radius > 0 and p.size:
        keep = _suppress(p, q, radius)
        p, q, c = p[keep], q[keep], c[keep]
    return p, q, c


def _check_minima_args(threshold, radius):
    if threshold is not None:
        threshold = float(threshold)
        if np.isnan(threshold):
            raise ValueError("threshold is NaN; pass a cost in metres or None for no threshold")
    if isinstance(radius, bool) or not isinstance(radius, (int, np.integer)) or radius < 0:
        raise ValueError(f"radius must be a non-negative integer number of frames, got {radius!r}")
    return threshold, int(radius)


def local_minima_2d(
    A,
    valid_a,
    B,
    valid_b,
    N,
    joint_mask=None,
    *,
    rows=None,
    cols=None,
    threshold: float | None = None,
    radius: int = 0,
    block: int = 2048,
):
    """Separated local minima of DistMotion(p, q) over all (or a block of) frame pairs.

    The surface is computed in blocks (each with a one-frame halo of real values, so a minimum
    at a block edge is judged against its true neighbours), never whole: memory is
    O(block^2 + number of local minima).  A local minimum is a defined pair no higher than its
    8 neighbours (undefined neighbours count as higher; ties go to the first in raster order).
    Minima in ``rows`` x ``cols`` are local minima of the whole surface.

    Parameters
    ----------
    A, valid_a, B, valid_b, N, joint_mask
        As for ``dist_motion``.
    rows, cols : (start, stop), optional
        Restrict p to rows and q to cols; default everything.
    threshold : float, optional
        Keep only minima with cost <= threshold (metres).
    radius : int
        Non-maximum suppression: a minimum is dropped when a cheaper kept one lies within
        ``radius`` frames in both p and q.  0 keeps every local minimum.
    block : int
        Block side in frames.

    Returns
    -------
    p, q : ndarray of shape (M,), int64
    cost : ndarray of shape (M,), float32
        Sorted by cost (then p, then q).
    """
    threshold, radius = _check_minima_args(threshold, radius)
    if isinstance(block, bool) or not isinstance(block, (int, np.integer)) or block < 1:
        raise ValueError(f"block must be a positive integer (frames per block side), got {block!r}")
    pre, (a0, b0), (R0, R1), (C0, C1) = _prepared_window(A, valid_a, B, valid_b, N, joint_mask, rows, cols, 1)
    Fa, Fb = a0 + pre.Fa, b0 + pre.Fb  # last frame + 1 held (the motion's end when it matters)
    ps, qs, cs = [], [], []
    for r0 in range(R0, R1, block):
        r1 = min(r0 + block, R1)
        h0, h1 = max(0, r0 - 1), min(Fa, r1 + 1)  # rows with their halo, absolute frames
        # skip blocks without a defined pair (cheap: window validity is known)
        if not pre.wa[h0 - a0 : h1 - a0].any():
            continue
        for c0 in range(C0, C1, block):
            c1 = min(c0 + block, C1)
            g0, g1 = max(0, c0 - 1), min(Fb, c1 + 1)
            if not pre.wb[g0 - b0 : g1 - b0].any():
                continue
            H = np.full((r1 - r0 + 2, c1 - c0 + 2), np.inf, dtype=np.float32)
            H[h0 - r0 + 1 : h1 - r0 + 1, g0 - c0 + 1 : g1 - c0 + 1] = pre.block(h0 - a0, h1 - a0, g0 - b0, g1 - b0)
            m = _minima_mask(H, 1, 1, _NEIGHBOURS)
            if threshold is not None:
                m &= H[1:-1, 1:-1] <= threshold
            i, j = np.nonzero(m)
            ps.append(i.astype(np.int64) + r0)
            qs.append(j.astype(np.int64) + c0)
            cs.append(H[1:-1, 1:-1][i, j])
    return _finish(ps, qs, cs, radius)


def local_minima_band(
    A,
    valid_a,
    N,
    joint_mask=None,
    *,
    min_lag: int,
    max_lag: int,
    threshold: float | None = None,
    radius: int = 0,
    chunk: int = 16384,
):
    """Separated local minima of DistMotion(p, q) within one motion for min_lag <= q - p <= max_lag.

    The self-loop search of long motions: time linear in F, memory O(chunk x lags).  Minima are
    local minima of the whole (p, q) surface (the same rule as ``local_minima_2d``): lags just
    outside the band are computed as a halo so minima on the band's edge are judged correctly.

    Parameters
    ----------
    A : array_like of shape (F, J, 3)
    valid_a : array_like of shape (F,), bool, or None (all valid)
    N : int
        Window half-width, >= 1.
    joint_mask : ndarray of shape (J,), bool, optional
    min_lag, max_lag : int
        Inclusive range of q - p.
    threshold : float, optional
        Keep only minima with cost <= threshold (metres).
    radius : int
        Non-maximum suppression radius in frames (in both p and q); 0 keeps all.
    chunk : int
        Rows (frames p) computed at once.

    Returns
    -------
    p, q : ndarray of shape (M,), int64
    cost : ndarray of shape (M,), float32
        Sorted by cost (then p, then q).
    """
    threshold, radius = _check_minima_args(threshold, radius)
    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise ValueError(f"chunk must be a positive integer number of frames, got {chunk!r}")
    pre = _Prepared(A, valid_a, None, None, N, joint_mask, same=True)
    lo, hi = _check_lags(min_lag, max_lag)
    F = pre.Fa
    L = hi - lo + 1
    # band coordinates (p, l) with lag = lo + l; neighbour (dp, dq) sits at (dp, dq - dp)
    offsets = tuple((dp, dq - dp, strict) for dp, dq, strict in _NEIGHBOURS)
    ps, qs, cs = [], [], []
    for r0 in range(0, F, chunk):
        r1 = min(r0 + chunk, F)
        if not pre.wa[max(0, r0 - 1) : r1 + 1].any():
            continue
        H = np.full((r1 - r0 + 2, L + 4), np.inf, dtype=np.float32)
        h0, h1 = max(0, r0 - 1), min(F, r1 + 1)
        H[h0 - r0 + 1 : h1 - r0 + 1] = _band_rows(pre, lo - 2, hi + 2, h0, h1)
        m = _minima_mask(H, 1, 2, offsets)
        core = H[1:-1, 2:-2]
        if threshold is not None:
            m &= core <= threshold
        i, l = np.nonzero(m)
        ps.append(i.astype(np.int64) + r0)
        qs.append(i.astype(np.int64) + r0 + lo + l)
        cs.append(core[i, l])
    return _finish(ps, qs, cs, radius)
