"""The faster kernels of the viewer package give what the straightforward ones gave (issue 16):
the block coder writes the bytes the frame-at-a-time functions write, the radix unique gives
numpy's unique (the clouds' kernels are in motion/clouds/test_fast_kernels.py)."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture
def prepared(paper4_prepared):
    return paper4_prepared


def _reference_frame(pts):
    from kinegraph.motion.io.viewer_package.codec import dequantise, morton_codes, morton_order, quantise_frame, varint_encode

    q, lo, ext = quantise_frame(pts, 8)
    order = morton_order(q)
    codes = morton_codes(q)[order]
    data = varint_encode(np.diff(codes, prepend=np.uint32(0)))
    err = float(np.abs(dequantise(q, lo, ext, 8) - pts).max()) if len(pts) else None
    return lo, ext, order, data, err


def test_block_coder_writes_the_bytes_of_the_frame_functions(prepared):
    from kinegraph.motion.io.viewer_package.kernels import code_frames

    rng = np.random.default_rng(5)
    m = prepared[2]
    frames = [np.asarray(m.cloud(f), np.float32) for f in range(0, 60, 7)]
    frames += [np.zeros((0, 3), np.float32), np.array([[0.1, -0.2, 2.5]], np.float32),  # empty, one point
               np.repeat(np.array([[0.3, 0.3, 2.0]], np.float32), 50, axis=0),  # a flat box (zero extent)
               (rng.normal(size=(3000, 3)) * [0.3, 0.8, 0.2] + [0, 0, 2.5]).astype(np.float32)]
    off = np.concatenate([[0], np.cumsum([len(f) for f in frames])]).astype(np.int64)
    boxes, buf, nbytes, order, errs = code_frames(np.concatenate(frames), off)
    for i, pts in enumerate(frames):
        lo, ext, ref_order, ref_data, ref_err = _reference_frame(pts)
        np.testing.assert_array_equal(boxes[i, 0], lo)
        np.testing.assert_array_equal(boxes[i, 1], ext)
        assert bytes(buf[4 * off[i] : 4 * off[i] + nbytes[i]]) == ref_data
        np.testing.assert_array_equal(order[off[i] : off[i + 1]] - off[i], ref_order)
        if ref_err is None:
            assert np.isnan(errs[i])
        else:
            assert float(np.float32(errs[i])) == ref_err


def test_radix_unique_is_numpys_unique():
    from kinegraph.motion.io.viewer_package.kernels import unique24

    rng = np.random.default_rng(9)
    for keys in (rng.integers(0, 1 << 24, 5000), rng.integers(0, 40, 3000), np.zeros(1, np.int64), np.zeros(0, np.int64),
                 np.array([(1 << 24) - 1, 0, 5, 5, (1 << 24) - 1])):
        keys = keys.astype(np.uint32)
        u, inv, cnt = unique24(keys)
        ru, rinv, rcnt = np.unique(keys, return_inverse=True, return_counts=True)
        np.testing.assert_array_equal(u, ru)
        np.testing.assert_array_equal(inv, rinv.ravel())
        np.testing.assert_array_equal(cnt, rcnt)
