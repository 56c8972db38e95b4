"""The viewer-package codec's numba kernels: a block's frames coded in one call, and a stable
radix sort of 24-bit keys (Morton codes, packed RGB colours).

Each kernel gives the bytes of its numpy reference in ``codec`` (``quantise_frame``,
``dequantise``, ``morton_order``, ``varint_encode``; ``np.unique``), which the fast-kernel
tests (``tests/backend/motion/io/viewer_package/test_viewer_package_kernels.py``) compare
them with.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def _spread3_one(v):
    x = np.uint32(v)
    x = (x | (x << np.uint32(8))) & np.uint32(0x0300F00F)
    x = (x | (x << np.uint32(4))) & np.uint32(0x030C30C3)
    x = (x | (x << np.uint32(2))) & np.uint32(0x09249249)
    return x


@numba.njit(cache=True, nogil=True)
def _radix_order24(codes, a, b):
    """Stable order of 24-bit codes (what ``np.argsort(kind="stable")`` gives): three passes of
    a least-significant-byte-first counting sort. ``a`` and ``b`` are scratch of codes' length."""
    n = codes.shape[0]
    for i in range(n):
        a[i] = i
    count = np.zeros(257, dtype=np.int64)
    for shift in (0, 8, 16):
        count[:] = 0
        for i in range(n):
            count[((codes[i] >> np.uint32(shift)) & np.uint32(0xFF)) + 1] += 1
        for d in range(256):
            count[d + 1] += count[d]
        for i in range(n):
            j = a[i]
            d = (codes[j] >> np.uint32(shift)) & np.uint32(0xFF)
            b[count[d]] = j
            count[d] += 1
        a, b = b, a
    return a[:n]


@numba.njit(cache=True, nogil=True)
def unique24_kernel(keys):
    n = keys.shape[0]
    o = _radix_order24(keys, np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64))
    inv = np.empty(n, dtype=np.int64)
    uniq = np.empty(n, dtype=np.uint32)
    counts = np.zeros(n, dtype=np.int64)
    u = -1
    for t in range(n):
        k = keys[o[t]]
        if u < 0 or uniq[u] != k:
            u += 1
            uniq[u] = k
        inv[o[t]] = u
        counts[u] += 1
    return uniq[: u + 1].copy(), inv, counts[: u + 1].copy()



@numba.njit(cache=True, nogil=True)
def code_frames(pts, off):
    """8-bit quantisation, Morton order and varint gaps of every frame of a block at once.

    The same arithmetic, in the same order, as ``quantise_frame``, ``dequantise``,
    ``morton_order`` and ``varint_encode`` frame by frame (so the bytes are identical); frame i's
    points are ``pts[off[i]:off[i + 1]]``. Returns the boxes (F, 2, 3), each frame's varint bytes
    in ``buf[4 off[i]:]`` with their count, the points' stored order (indices into ``pts``) and
    each frame's largest quantisation error (NaN for an empty frame).
    """
    F = off.shape[0] - 1
    P = pts.shape[0]
    top = 255.0
    boxes = np.zeros((F, 2, 3), dtype=np.float32)
    order = np.empty(P, dtype=np.int64)
    buf = np.empty(4 * P, dtype=np.uint8)
    nbytes = np.zeros(F, dtype=np.int64)
    errs = np.full(F, np.nan, dtype=np.float64)
    most = 0
    for i in range(F):
        most = max(most, off[i + 1] - off[i])
    tmp_a = np.empty(most, dtype=np.int64)
    tmp_b = np.empty(most, dtype=np.int64)
    for i in range(F):
        a = off[i]
        b = off[i + 1]
        n = b - a
        if n == 0:
            continue
        lo = np.empty(3, dtype=np.float32)
        ext = np.empty(3, dtype=np.float32)
        for c in range(3):
            mn = np.float64(pts[a, c])
            mx = mn
            for j in range(a + 1, b):
                v = np.float64(pts[j, c])
                if v < mn:
                    mn = v
                if v > mx:
                    mx = v
            lo[c] = np.float32(mn)
            ext[c] = np.float32(mx - np.float64(lo[c]))
            boxes[i, 0, c] = lo[c]
            boxes[i, 1, c] = ext[c]
        codes = np.empty(n, dtype=np.uint32)
        err = np.float32(0.0)
        for j in range(n):
            code = np.uint32(0)
            for c in range(3):
                lo64 = np.float64(lo[c])
                e64 = np.float64(ext[c])
                safe = e64 if ext[c] > 0 else 1.0
                qv = np.rint((np.float64(pts[a + j, c]) - lo64) / safe * top)
                if qv < 0.0:
                    qv = 0.0
                if qv > top:
                    qv = top
                qi = np.uint8(qv)
                dq = np.float32(lo64 + np.float64(qi) / top * e64)
                d = abs(dq - pts[a + j, c])
                if d > err:
                    err = d
                code |= _spread3_one(qi) << np.uint32(c)
            codes[j] = code
        errs[i] = err
        o = _radix_order24(codes, tmp_a, tmp_b)  # stable: ties keep the input order
        prev = np.uint32(0)
        w = 4 * a
        for j in range(n):
            order[a + j] = a + o[j]
            v = codes[o[j]] - prev
            prev = codes[o[j]]
            while v >= np.uint32(0x80):
                buf[w] = np.uint8((v & np.uint32(0x7F)) | np.uint32(0x80))
                v = v >> np.uint32(7)
                w += 1
            buf[w] = np.uint8(v)
            w += 1
        nbytes[i] = w - 4 * a
    return boxes, buf, nbytes, order, errs


def unique24(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``np.unique(keys, return_inverse=True, return_counts=True)`` of keys below 2**24, by radix sort."""
    uniq, inv, counts = unique24_kernel(np.ascontiguousarray(keys, dtype=np.uint32))
    return uniq, inv, counts
