"""The viewer package's codec: how one frame's points and colours become bytes, and back.

Positions: quantised to 8 or 16 bits inside the frame's bounding box; 8-bit points stored in
Morton (Z-order) order as LEB128 varint gaps. Colours: a palette of at most 256 and one index a
point, as runs where neighbours share a colour. ``kernels`` codes a whole block at once with the
same arithmetic; ``blocks`` lays the results out.
"""

from __future__ import annotations

import numpy as np

from kinegraph.motion.io.viewer_package.kernels import unique24


# ---------------------------------------------------------------------------------- quantisation
def quantise_frame(points: np.ndarray, bits: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quantise one frame's points inside their bounding box.

    Parameters
    ----------
    points : ndarray of shape (Pf, 3), float32
    bits : int
        8 or 16.

    Returns
    -------
    q : ndarray of shape (Pf, 3), uint8 or uint16
    lo : ndarray of shape (3,), float32
        Box minimum.
    extent : ndarray of shape (3,), float32
        Box size; a point decodes as ``lo + q / (2**bits - 1) * extent``.
    """
    top = (1 << bits) - 1
    dtype = np.uint8 if bits == 8 else np.uint16
    if len(points) == 0:
        return np.zeros((0, 3), dtype), np.zeros(3, np.float32), np.zeros(3, np.float32)
    pts = points.astype(np.float64)
    lo = pts.min(axis=0).astype(np.float32)
    extent = (pts.max(axis=0) - lo).astype(np.float32)
    safe = np.where(extent > 0, extent, 1.0).astype(np.float64)
    q = np.rint((pts - lo.astype(np.float64)) / safe * top)
    return np.clip(q, 0, top).astype(dtype), lo, extent


def dequantise(q: np.ndarray, lo: np.ndarray, extent: np.ndarray, bits: int) -> np.ndarray:
    """Inverse of ``quantise_frame``: positions (Pf, 3) float32, metres."""
    top = (1 << bits) - 1
    return (lo.astype(np.float64) + q.astype(np.float64) / top * extent.astype(np.float64)).astype(np.float32)


def quantisation_step_m(extent: np.ndarray, bits: int) -> np.ndarray:
    """Quantisation step per axis (m) of a frame whose box has size ``extent`` (3,)."""
    return np.asarray(extent, np.float64) / ((1 << bits) - 1)


# ---------------------------------------------------------------------------------- point coding
def _spread3(v: np.ndarray) -> np.ndarray:
    """Bits of 8-bit values spread to every third bit (b0 -> 0, b1 -> 3, ...)."""
    x = v.astype(np.uint32)
    x = (x | (x << 8)) & np.uint32(0x0300F00F)
    x = (x | (x << 4)) & np.uint32(0x030C30C3)
    x = (x | (x << 2)) & np.uint32(0x09249249)
    return x


def _compact3(x: np.ndarray) -> np.ndarray:
    x = x.astype(np.uint32) & np.uint32(0x09249249)
    x = (x | (x >> 2)) & np.uint32(0x030C30C3)
    x = (x | (x >> 4)) & np.uint32(0x0300F00F)
    x = (x | (x >> 8)) & np.uint32(0x000000FF)
    return x.astype(np.uint8)


def morton_codes(q: np.ndarray) -> np.ndarray:
    """Morton (Z-order) code of 8-bit points (Pf, 3): x in bit 0, y in bit 1, z in bit 2 of each triple."""
    return _spread3(q[:, 0]) | (_spread3(q[:, 1]) << 1) | (_spread3(q[:, 2]) << 2)


def morton_decode(codes: np.ndarray) -> np.ndarray:
    """Inverse of ``morton_codes``: 8-bit points (Pf, 3) of Morton codes (Pf,)."""
    q = np.empty((len(codes), 3), np.uint8)
    q[:, 0], q[:, 1], q[:, 2] = _compact3(codes), _compact3(codes >> 1), _compact3(codes >> 2)
    return q


def morton_order(q: np.ndarray) -> np.ndarray:
    """Order in which a frame's 8-bit points (Pf, 3) are stored: by Morton code, ties kept in input order."""
    return np.argsort(morton_codes(q), kind="stable")


def varint_encode(values: np.ndarray) -> bytes:
    """LEB128 (7 bits a byte, low first, high bit = more) of non-negative integers < 2**28."""
    v = np.asarray(values, np.uint32)
    if len(v) == 0:
        return b""
    nb = 1 + (v >= 1 << 7).astype(np.int64) + (v >= 1 << 14) + (v >= 1 << 21)
    start = np.concatenate([[0], np.cumsum(nb)[:-1]])
    out = np.zeros(int(nb.sum()), np.uint8)
    for k in range(4):
        has = nb > k
        byte = (v[has] >> np.uint32(7 * k)) & np.uint32(0x7F)
        more = (nb[has] > k + 1).astype(np.uint8) << 7
        out[start[has] + k] = byte.astype(np.uint8) | more
    return out.tobytes()


def varint_decode(data: bytes | np.ndarray, count: int) -> np.ndarray:
    """Inverse of ``varint_encode``: the first ``count`` integers (uint32)."""
    b = np.frombuffer(data, np.uint8) if isinstance(data, (bytes, bytearray, memoryview)) else np.asarray(data, np.uint8)
    ends = np.flatnonzero(b < 0x80)[:count]
    if len(ends) < count:
        raise ValueError(f"varint stream holds {len(ends)} values, {count} expected: the block is damaged; download it again")
    starts = np.concatenate([[0], ends[:-1] + 1])
    out = np.zeros(count, np.uint32)
    for k in range(4):
        has = starts + k <= ends
        out[has] |= (b[starts[has] + k].astype(np.uint32) & np.uint32(0x7F)) << np.uint32(7 * k)
    return out


# ---------------------------------------------------------------------------------- colours
def color_runs_encode(index: np.ndarray) -> bytes:
    """Palette indices (uint8) as runs: for each run of equal indices, the index byte, then the
    run's length as a LEB128 varint (``varint_encode``)."""
    idx = np.asarray(index, np.uint8)
    if len(idx) == 0:
        return b""
    starts = np.concatenate([[0], np.flatnonzero(idx[1:] != idx[:-1]) + 1])
    lengths = np.diff(np.concatenate([starts, [len(idx)]]))
    # interleave: index byte, then the varint bytes of its length
    nb = 1 + (lengths >= 1 << 7).astype(np.int64) + (lengths >= 1 << 14) + (lengths >= 1 << 21)
    out = np.zeros(int((1 + nb).sum()), np.uint8)
    pos = np.concatenate([[0], np.cumsum(1 + nb)[:-1]])
    out[pos] = idx[starts]
    var = np.frombuffer(varint_encode(lengths), np.uint8)
    vpos = np.concatenate([[0], np.cumsum(nb)[:-1]])
    for k in range(4):
        has = nb > k
        out[pos[has] + 1 + k] = var[vpos[has] + k]
    return out.tobytes()


def color_runs_decode(data: bytes | np.ndarray, count: int) -> np.ndarray:
    """Inverse of ``color_runs_encode``: ``count`` palette indices (uint8)."""
    b = np.frombuffer(data, np.uint8) if isinstance(data, (bytes, bytearray, memoryview)) else np.asarray(data, np.uint8)
    out = np.empty(count, np.uint8)
    i = f = 0
    while i < len(b):
        k = int(b[i])
        i += 1
        n = shift = 0
        while True:
            if i >= len(b):
                raise ValueError("colour runs end inside a run length: the block is damaged; download it again")
            v = int(b[i])
            i += 1
            n |= (v & 0x7F) << shift
            shift += 7
            if v < 0x80:
                break
        if f + n > count:
            raise ValueError(f"colour runs hold more than {count} points: the block is damaged; download it again")
        out[f : f + n] = k
        f += n
    if f != count:
        raise ValueError(f"colour runs hold {f} points, {count} expected: the block is damaged; download it again")
    return out


def palette_colors(colors: np.ndarray, max_colors: int = 256, seed: int = 0) -> tuple[np.ndarray, np.ndarray, int]:
    """A palette of at most ``max_colors`` colours and each point's index into it.

    Parameters
    ----------
    colors : ndarray of shape (P, 3), uint8

    Returns
    -------
    palette : ndarray of shape (K, 3), uint8
    index : ndarray of shape (P,), uint8
    max_error : int
        Largest difference of a channel between a colour and its palette entry (0: exact, which
        it is whenever there are at most ``max_colors`` distinct colours).
    """
    c = np.asarray(colors, np.uint8).reshape(-1, 3)
    key = (c[:, 0].astype(np.uint32) << 16) | (c[:, 1].astype(np.uint32) << 8) | c[:, 2]
    uniq, inv, _ = unique24(key)  # np.unique's result, by radix sort (keys are 24-bit)
    ucol = np.stack([(uniq >> 16) & 255, (uniq >> 8) & 255, uniq & 255], axis=1).astype(np.uint8)
    if len(uniq) <= max_colors:
        return ucol, inv.astype(np.uint8), 0
    from scipy.spatial import cKDTree

    # more colours: cluster the occupied cells of a 5-6-5 bit RGB grid (at most 65,536, weighted by
    # their point counts), starting from the most popular cells, with a few Lloyd iterations
    cell = ((c[:, 0].astype(np.uint32) >> 3) << 11) | ((c[:, 1].astype(np.uint32) >> 2) << 5) | (c[:, 2] >> 3)
    ucell, cinv, counts = unique24(cell)
    means = np.stack([np.bincount(cinv, weights=c[:, k].astype(np.float64), minlength=len(ucell)) for k in range(3)], axis=1) / counts[:, None]
    if len(ucell) <= max_colors:
        centres, assign = means, np.arange(len(ucell))
    else:
        centres = means[np.argsort(-counts, kind="stable")[:max_colors]].copy()
        for _ in range(6):
            _, assign = cKDTree(centres).query(means)
            w = np.bincount(assign, weights=counts, minlength=max_colors)
            sums = np.stack([np.bincount(assign, weights=means[:, k] * counts, minlength=max_colors) for k in range(3)], axis=1)
            used = w > 0
            centres[used] = sums[used] / w[used, None]
        _, assign = cKDTree(centres).query(means)
    palette = np.clip(np.rint(centres), 0, 255).astype(np.uint8)
    index = assign[cinv].astype(np.uint8)
    err = int(np.abs(palette[index].astype(np.int16) - c.astype(np.int16)).max())
    return palette, index, err
