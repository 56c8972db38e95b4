"""The checked inputs of DistPose and DistMotion (``distance``, ``distance_kernels``, ``distance_reference``).

Joints, validity flags, joint masks, window half-widths and frame ranges are checked here with
messages that say what to pass; ``prepare_pair`` masks and checks two motions at once and
``window_valid`` gives the frames whose whole DistMotion window p+1-N .. p+N is defined.
"""

from __future__ import annotations

import numpy as np


def check_N(N: int) -> int:
    if isinstance(N, bool) or not isinstance(N, (int, np.integer)):
        raise TypeError(f"N (window half-width) must be an integer, got {type(N).__name__}")
    if N < 1:
        raise ValueError(f"N (window half-width) must be >= 1, got {N}; the window of frame p is p+1-N .. p+N")
    return int(N)


def check_joints(A, name: str) -> np.ndarray:
    A = np.asarray(A)
    if A.dtype.kind not in "fiu":
        raise TypeError(f"{name} must hold real numbers, got dtype {A.dtype}")
    if A.ndim != 3 or A.shape[2] != 3:
        raise ValueError(f"{name} must have shape (F, J, 3), got {A.shape}; pass motion.joints")
    if A.shape[1] == 0:
        raise ValueError(f"{name} has no joints (shape {A.shape})")
    return A


def check_valid(valid, F: int, name: str) -> np.ndarray:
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


def check_mask(joint_mask, J: int) -> np.ndarray | None:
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


def prepare_joints(A, valid, joint_mask, name: str, first: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The masked joints (a view when no mask) and the valid flags, checked.

    ``first`` is the frame number of ``A[0]`` in the caller's motion (for messages).

    Raises ``ValueError`` when a valid frame holds NaN or infinite coordinates.
    """
    A = check_joints(A, name)
    v = check_valid(valid, A.shape[0], f"valid_{name.lower()}")
    X = A if joint_mask is None else A[:, joint_mask]
    finite = np.isfinite(X).all(axis=(1, 2))
    bad = np.flatnonzero(v & ~finite)
    if bad.size:
        raise ValueError(
            f"{name} has NaN or infinite coordinates in valid frame(s) {(bad[:5] + first).tolist()}"
            f"{' ...' if bad.size > 5 else ''}; mark those frames invalid or repair them first"
        )
    return X, v


def zeroed(X: np.ndarray, v: np.ndarray, dtype, centre=0.0) -> np.ndarray:
    """New array ``X - centre`` in ``dtype`` (subtracted in float64) with invalid frames zero."""
    out = np.empty(X.shape, dtype=dtype)
    np.subtract(X, np.asarray(centre, dtype=np.float64), out=out, casting="unsafe")
    out[~v] = 0
    return out


def prepare_pair(A, valid_a, B, valid_b, N, joint_mask, first=(0, 0)):
    N = check_N(N)
    A = check_joints(A, "A")
    B = check_joints(B, "B")
    if A.shape[1] != B.shape[1]:
        raise ValueError(
            f"A has {A.shape[1]} joints but B has {B.shape[1]}; map both to one joint set "
            "(kinegraph.motion.joints) and pass joint_mask for the joints present in both"
        )
    mask = check_mask(joint_mask, A.shape[1])
    XA, va = prepare_joints(A, valid_a, mask, "A", first[0])
    XB, vb = prepare_joints(B, valid_b, mask, "B", first[1])
    return XA, va, XB, vb, N


def check_range(r, F: int, name: str) -> tuple[int, int]:
    if r is None:
        return 0, F
    try:
        r0, r1 = (int(x) for x in r)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a pair (start, stop) of frame indices, got {r!r}") from None
    if not 0 <= r0 <= r1 <= F:
        raise ValueError(f"{name}={r!r} must satisfy 0 <= start <= stop <= {F} (frames of the motion)")
    return r0, r1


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
    N = check_N(N)
    v = np.asarray(valid)
    if v.ndim != 1:
        raise ValueError(f"valid must have shape (F,), got {v.shape}")
    v = check_valid(v, v.shape[0], "valid")
    F = v.shape[0]
    out = np.zeros(F, dtype=bool)
    if F < 2 * N:
        return out
    bad = np.concatenate(([0], np.cumsum(~v)))
    p = np.arange(N - 1, F - N)
    out[p] = (bad[p + N + 1] - bad[p + 1 - N]) == 0
    return out
