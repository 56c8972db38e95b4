"""Exports of a built motion graph into formats other tools open (backend/docs/exports.md).

``export_result(result, fmt, out, motion=..., route=...)`` writes

- ``bvh``: a rigged skeleton (fixed bone lengths, per-frame rotations) of a motion or a route;
- ``glb``: glTF 2.0 binary with a skinned skeleton, a body mesh skinned to it and one animation
  clip per motion, loop and transition, plus a state-machine sidecar JSON beside it;
- ``ply``: one binary PLY point cloud per shown frame (a folder, or a .zip);
- ``mp4`` / ``gif`` / ``webp``: a video rendered headless with ffmpeg, and a poster PNG beside it.

The clip shown is chosen by ``motion`` (a motion as stored) or ``route`` (a tour through motions
as the graph's player plays it; a route of one motion is one pass of its spliced loop); with
neither, a tour through every motion (the GLB: every clip of the graph).

This package sits above the core (``kinegraph.motion``) and below the command line and the
jobs; it imports no web, database or job code.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Callable, Sequence

from kinegraph.export.clip import Clip, motion_clip, route_clip, tour_ids

#: format -> what it writes (the CLI's and the API's list)
FORMATS: dict[str, str] = {
    "bvh": "BVH skeleton (text), metres, y up",
    "glb": "glTF 2.0 binary: skinned skeleton, body mesh, clips per motion/loop/transition, state-machine JSON",
    "ply": "binary PLY point cloud per frame (a folder, or a .zip)",
    "mp4": "H.264 video of the route or motion, with a poster PNG",
    "gif": "animated GIF of the route or motion, with a poster PNG",
    "webp": "animated WebP of the route or motion, with a poster PNG",
}

Progress = Callable[[str, float], None]


def choose_clip(result, motion: str | None = None, route: Sequence[str] | None = None) -> Clip:
    """The clip an export shows: a motion as stored, a route, or a tour through every motion."""
    if motion is not None and route is not None:
        raise ValueError("give either a motion or a route, not both")
    if motion is not None:
        return motion_clip(result, motion)
    if route is not None:
        return route_clip(result, list(route))
    return route_clip(result, tour_ids(result))


def check_request(result, fmt: str, motion: str | None = None, route: Sequence[str] | None = None) -> None:
    """``ValueError`` saying what is wrong with an export request, before any work is done."""
    if fmt not in FORMATS:
        raise ValueError(f"unsupported export format {fmt!r}; choose one of {', '.join(FORMATS)}")
    if motion is not None and route is not None:
        raise ValueError("give either a motion or a route, not both")
    if motion is not None:
        result.index(motion)
    if route is not None:
        ids = [str(m).strip() for m in route]
        if not ids or any(not m for m in ids):
            raise ValueError("the route is empty; give motion ids, e.g. m1,m2")
        for m in ids:
            result.index(m)


def _tmp(out: Path) -> Path:
    return out.with_name(f".{out.name}.{os.getpid()}.tmp")


def export_result(result, fmt: str, out: str | os.PathLike, *, motion: str | None = None,
                  route: Sequence[str] | None = None, progress: Progress | None = None,
                  cancel: Callable[[], bool] | None = None, options: dict | None = None) -> dict:
    """Write ``result`` in format ``fmt`` to ``out``; returns a report (``files`` written, frame
    counts, and per format its figures, e.g. the BVH's position error)."""
    from kinegraph.motion.cancel import check

    check_request(result, fmt, motion, route)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    prog = progress or (lambda stage, f: None)
    opts = dict(options or {})

    def step(stage: str, f: float) -> None:
        check(cancel, f"export ({stage})")
        prog(stage, f)

    step("choosing frames", 0.0)
    if fmt == "glb":
        from kinegraph.export.gltf import write_glb

        return write_glb(result, out, motion=motion, route=route, progress=step)
    clip = choose_clip(result, motion, route)
    if fmt == "bvh":
        from kinegraph.export.bvh import write_bvh
        from kinegraph.export.clip import clip_joints, clip_present
        from kinegraph.export.rig import fit_rig, position_error

        joints, ok = clip_joints(result, clip)
        step("fitting the rig", 0.1)
        rig = fit_rig(joints, clip_present(result, clip), ok)
        err = position_error(rig, joints, ok)
        tmp = _tmp(out)
        try:
            with open(tmp, "w", encoding="ascii", newline="\n") as fh:
                write_bvh(rig, result.params.fps, fh, progress=lambda f: step("writing", 0.2 + 0.8 * f))
            os.replace(tmp, out)
        finally:
            tmp.unlink(missing_ok=True)
        return {"format": "bvh", "clip": clip.name, "frames": len(clip), "fps": result.params.fps,
                "joints": 20, "files": [str(out)], "position_error_m": err}
    if fmt == "ply":
        from kinegraph.export.ply import write_ply_sequence

        return write_ply_sequence(result, clip, out, progress=step)
    from kinegraph.export.video import write_video

    return write_video(result, clip, out, fmt, progress=step, **opts)


__all__ = ["FORMATS", "export_result", "check_request", "choose_clip"]
