"""PLY sequences: one binary little-endian PLY point cloud per shown frame.

Each file holds ``element vertex N`` with ``float x, y, z`` (metres, the capture's camera space,
y up, right-handed; route frames placed by the player's floor alignments) and, where captured,
``uchar red, green, blue``. Files are named ``frame_000000.ply`` ... in shown order; ``frames.json``
beside them says which captured or spliced frame each one is. Written into a folder, or into a
.zip (stored, not compressed: float coordinates barely compress) that is filled frame by frame,
so a long sequence never sits in memory.
"""

from __future__ import annotations

import json
import os
import shutil
import zipfile
from pathlib import Path

import numpy as np

from kinegraph.export.clip import Clip, frame_cloud, has_clouds


def ply_bytes(points: np.ndarray, colors: np.ndarray | None = None) -> bytes:
    """A binary little-endian PLY of ``points`` (P, 3) and optional ``colors`` (P, 3) uint8."""
    pts = np.asarray(points, np.float32).reshape(-1, 3)
    head = ["ply", "format binary_little_endian 1.0", "comment kinegraph export: metres, y up, right-handed",
            f"element vertex {len(pts)}", "property float x", "property float y", "property float z"]
    if colors is not None:
        head += ["property uchar red", "property uchar green", "property uchar blue"]
        rec = np.empty(len(pts), dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("r", "u1"), ("g", "u1"), ("b", "u1")])
        rec["x"], rec["y"], rec["z"] = pts[:, 0], pts[:, 1], pts[:, 2]
        c = np.asarray(colors, np.uint8).reshape(-1, 3)
        rec["r"], rec["g"], rec["b"] = c[:, 0], c[:, 1], c[:, 2]
        body = rec.tobytes()
    else:
        body = pts.astype("<f4").tobytes()
    return ("\n".join(head + ["end_header"]) + "\n").encode("ascii") + body


def write_ply_sequence(result, clip: Clip, out: Path, progress=None) -> dict:
    """Write the clip's clouds as PLY files into folder ``out`` (or the zip ``out`` when it ends
    in .zip); ``ValueError`` when a frame has no cloud."""
    prog = progress or (lambda s, f: None)
    if not has_clouds(result, clip):
        raise ValueError("these frames have no point clouds: the motions were captured without one (or, from the "
                         "command line, give --recordings with the files of the build); choose bvh, glb or a video")
    out = Path(out)
    as_zip = out.suffix.lower() == ".zip"
    if not as_zip and out.exists() and (not out.is_dir() or (any(out.iterdir()) and not (out / "frames.json").is_file())):
        raise ValueError(f"{out} exists and is not an earlier PLY export (no frames.json in it); give a new folder "
                         "or a .zip file, so nothing else there is replaced")
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    names, counts, index = [], [], []
    try:
        zf = zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_STORED, allowZip64=True) if as_zip else None
        if zf is None:
            tmp.mkdir(parents=True)
        for r in range(len(clip)):
            pts, col = frame_cloud(result, clip, r)
            name = f"frame_{r:06d}.ply"
            data = ply_bytes(pts, col)
            if zf is not None:
                zf.writestr(name, data)
            else:
                (tmp / name).write_bytes(data)
            names.append(name)
            counts.append(int(len(pts)))
            m, f, s, k = clip.frames[r]
            index.append({"file": name, "motion": result.ids[m], "frame": f if s < 0 else None,
                          "splice": s if s >= 0 else None, "k": k if s >= 0 else None, "points": int(len(pts))})
            if r % 16 == 0:
                prog("writing point clouds", 0.05 + 0.9 * r / len(clip))
        meta = json.dumps({"format": "kinegraph.ply-sequence/1", "fps": float(result.params.fps), "clip": clip.name,
                           "frames": index}, indent=1)
        if zf is not None:
            zf.writestr("frames.json", meta)
            zf.close()
        else:
            (tmp / "frames.json").write_text(meta)
        if out.is_dir() and not as_zip:
            shutil.rmtree(out)
        os.replace(tmp, out)
    finally:
        if tmp.is_dir():
            shutil.rmtree(tmp, ignore_errors=True)
        elif tmp.exists():
            tmp.unlink()
    return {"format": "ply", "clip": clip.name, "frames": len(clip), "fps": float(result.params.fps),
            "files": [str(out)], "points": int(sum(counts)), "points_per_frame": counts}
