"""Tiny files in the readers' formats, made in code."""

from __future__ import annotations

import numpy as np


def msrc12_text(frames: int) -> bytes:
    """An MSRC-12 style file: `t x0 y0 z0 w0 ... x19 y19 z19 w19`, t in microseconds."""
    rng = np.random.default_rng(1)
    base = rng.normal(0, 0.3, (20, 3)) + [0, 0.5, 2.5]
    lines = []
    for f in range(frames):
        j = base + 0.05 * np.sin(f / 5 + np.arange(20)[:, None])
        cols = [str(f * 33333)] + [f"{v:.5f}" for row in j for v in (*row, 1.0)]
        lines.append(" ".join(cols))
    return ("\n".join(lines) + "\n").encode()
