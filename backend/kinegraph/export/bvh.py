"""BVH (Biovision hierarchy) of a rig: metres, y up, right-handed, the capture's coordinates.

The hierarchy is the Kinect v1 skeleton rooted at HipCenter; every joint has the channels
``Zrotation Xrotation Yrotation`` (the root ``Xposition Yposition Zposition`` first), so a
joint's local rotation is ``Rz @ Rx @ Ry`` in degrees, as ``kinegraph.motion.io.bvh`` reads it.
Leaves (Head, hands, feet) end in an ``End Site`` along their bone. Offsets are the rig's rest
pose: a T-pose facing +z. Angles are unwrapped over frames (no 360-degree jumps).
"""

from __future__ import annotations

from typing import IO

import numpy as np

from kinegraph.export.rig import CHILDREN, ORDER, Rig, euler_zxy
from kinegraph.motion.joints import KINECT_V1_NAMES


def _fmt(v: np.ndarray) -> str:
    return " ".join(f"{x:.6f}" for x in v)


def hierarchy(rig: Rig) -> list[str]:
    """The HIERARCHY section's lines."""
    lines = ["HIERARCHY"]

    def joint(j: int, depth: int) -> None:
        pad = "  " * depth
        head = "ROOT" if j == 0 else "JOINT"
        lines.append(f"{pad}{head} {KINECT_V1_NAMES[j]}")
        lines.append(f"{pad}{{")
        lines.append(f"{pad}  OFFSET {_fmt(rig.offsets[j] if j else np.zeros(3))}")
        ch = "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation" if j == 0 else \
            "CHANNELS 3 Zrotation Xrotation Yrotation"
        lines.append(f"{pad}  {ch}")
        if CHILDREN[j]:
            for c in CHILDREN[j]:
                joint(c, depth + 1)
        else:
            lines.extend([f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET {_fmt(rig.end_site(j))}", f"{pad}  }}"])
        lines.append(f"{pad}}}")

    joint(0, 0)
    return lines


def channel_values(rig: Rig) -> np.ndarray:
    """(F, 3 + 3 * 20) channel values in the order of ``hierarchy`` (depth first)."""
    L = rig.local_rotations()
    ang = euler_zxy(L)  # (F, 20, 3) degrees
    ang = np.degrees(np.unwrap(np.radians(ang), axis=0))
    order: list[int] = []

    def walk(j: int) -> None:
        order.append(j)
        for c in CHILDREN[j]:
            walk(c)

    walk(0)
    return np.concatenate([rig.root, ang[:, order].reshape(rig.n_frames, -1)], axis=1)


def write_bvh(rig: Rig, fps: float, out: IO[str], progress=None) -> None:
    """Write the rig as BVH text to ``out`` (frames in blocks, so a long take streams)."""
    if fps <= 0:
        raise ValueError(f"fps must be positive, got {fps}")
    out.write("\n".join(hierarchy(rig)) + "\n")
    out.write(f"MOTION\nFrames: {rig.n_frames}\nFrame Time: {1.0 / fps:.8f}\n")
    vals = channel_values(rig)
    step = 2000
    for a in range(0, len(vals), step):
        block = vals[a: a + step]
        out.write("\n".join(" ".join(f"{x:.5f}" for x in row) for row in block) + "\n")
        if progress:
            progress(min(1.0, (a + len(block)) / len(vals)))


__all__ = ["write_bvh", "hierarchy", "channel_values", "ORDER"]
