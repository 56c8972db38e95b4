"""A folder of 16-bit PNG depth frames (+ an optional skeleton) read as a Motion with clouds.

Frames are the folder's ``*.png`` files in natural name order (``2.png`` before ``10.png``),
one per frame, all the same size, 16-bit greyscale; 0 means "no data" (``depth_png``).  Depth in
metres is ``depth_scale * value + depth_offset`` (default: millimetres, ``0.001 * value``), pixel
(u, v) of a PNG is pixel (u + crop_x, v + crop_y) of the sensor's full frame, and points are
deprojected with the camera model of :mod:`kinegraph.motion.camera` (Kinect skeleton space:
y up, z away, x to the sensor's left).

When the mapping is not given it is estimated from a skeleton of the same capture
(``depth_fit``: camera, crop, then depth scale and offset), as for MSR Action3D, whose
segmented depth PNGs come without units or crop. (On MSR Action3D the inferred HipCenter and
Spine sit about 20 cm behind the surface.)

How well it fits (reprojection residual in pixels, depth residual in metres, share of joints
inside the silhouette and behind the surface) goes into ``meta["depth_fit"]``.
"""

from __future__ import annotations

import os
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from kinegraph.motion.camera import DepthCamera
from kinegraph.motion.io.depth_fit import DepthFitParams, fit_camera, fit_crop, fit_depth_mapping, project_joints, values_at
from kinegraph.motion.io.depth_png import check_png_heads, png_files, read_depth_png
from kinegraph.motion.io.errors import ReaderError
from kinegraph.motion.types import Motion


# ---------------------------------------------------------------------------- skeleton files
def _find_skeleton(folder: Path) -> tuple[Path | None, bool]:
    """The one ``*_skeleton3D.txt`` in the folder, else in its parent; and whether it was beside the PNGs."""
    for place, beside in ((folder, True), (folder.parent, False)):
        cands = sorted(place.glob("*_skeleton3D.txt"))
        if len(cands) == 1:
            return cands[0], beside
        if len(cands) > 1:
            return None, beside
    return None, False


def _read_screen_skeleton(path: Path, frames: int) -> np.ndarray | None:
    """MSR ``*_skeleton.txt``: (F, 20, 4) u, v, depth, confidence in Kinect v1 order, or None."""
    from kinegraph.motion.io.msr_action3d import MSR_TO_V1

    if not path.is_file():
        return None
    try:
        a = np.loadtxt(path, dtype=np.float64, ndmin=2)
    except ValueError as exc:
        raise ReaderError(str(path), f"not a table of numbers ({exc})") from None
    if a.shape[1] != 4 or a.shape[0] != frames * 20:
        raise ReaderError(str(path), f"{a.shape[0]} lines of {a.shape[1]} columns; expected {frames * 20} lines "
                                     "of 'u v depth confidence' (20 per frame, one frame per PNG)")
    return a.reshape(frames, 20, 4)[:, MSR_TO_V1]


def _load_skeleton(skeleton: Any, n_frames: int, folder: Path) -> tuple[Motion | None, np.ndarray | None]:
    """The 3D skeleton motion and, when beside it, the screen-space skeleton."""
    if skeleton is False:
        return None, None
    beside = True
    if skeleton is None:
        path, beside = _find_skeleton(folder)
        if path is None:
            return None, None
    elif isinstance(skeleton, Motion):
        m = skeleton.to_kinect_v1()
        if m.n_frames != n_frames:
            raise ValueError(f"the skeleton has {m.n_frames} frames but the folder {n_frames} PNG frames; "
                             "give the skeleton of this capture")
        return m, None
    else:
        path = Path(skeleton)
        if not path.is_file():
            raise FileNotFoundError(f"{path}: skeleton file not found")
    from kinegraph.motion.io import load_motion

    try:
        m = load_motion(path).to_kinect_v1()
    except ValueError:
        if skeleton is None and not beside:
            return None, None  # an unreadable file in the parent folder is not this capture's skeleton
        raise
    if m.n_frames != n_frames and skeleton is None and not beside:
        return None, None  # a skeleton of something else in the parent folder: not this capture's
    if m.n_frames != n_frames:
        raise ReaderError(str(path), f"{m.n_frames} skeleton frames for {n_frames} PNG frames in {folder}; "
                                     "give the skeleton of this capture (or skeleton=False)")
    screen_path = path.with_name(path.name.replace("_skeleton3D", "_skeleton"))
    screen = _read_screen_skeleton(screen_path, n_frames) if screen_path != path else None
    return m, screen


def load_depth_sequence(
    folder: str | os.PathLike,
    *,
    skeleton: Any = None,
    intrinsics: dict[str, Any] | None = None,
    depth_scale: float | None = None,
    depth_offset: float | None = None,
    crop_x: int | None = None,
    crop_y: int | None = None,
    fps: float | None = None,
    name: str | None = None,
    fit: DepthFitParams | None = None,
) -> Motion:
    """Read a folder of 16-bit PNG depth frames as a Motion with one cloud per frame.

    Parameters
    ----------
    folder : path
        Folder of ``*.png`` frames (or a folder holding exactly one such sub-folder).
    skeleton : path, Motion or False, optional
        Skeleton of the same capture, one frame per PNG (any format ``io.load_motion`` reads).
        By default the one ``*_skeleton3D.txt`` in the folder or its parent, if there is
        exactly one; ``False`` for none.  An MSR ``*_skeleton.txt`` beside it is used to fit
        the camera.
    intrinsics : dict, optional
        ``fx, fy, cx, cy, width, height`` of the full frame.  Default: fitted from the screen
        skeleton, else Kinect v1 for a 640x480 or 320x240 PNG.
    depth_scale, depth_offset : float, optional
        Metres per PNG unit and offset.  Default: fitted from the skeleton, else 0.001 and 0
        (millimetres).
    crop_x, crop_y : int, optional
        Full-frame column and row of the PNGs' pixel (0, 0).  Default: fitted from the
        skeleton when the PNG is smaller than the frame, else 0.
    fps : float, optional
        Frame rate (default: the skeleton's, else 30).
    name : str, optional
    fit : DepthFitParams, optional

    Returns
    -------
    Motion
        Skeleton (or all frames invalid when there is none), ``points``/``point_offsets`` in
        metres, camera space; ``intrinsics`` of the full frame; ``meta["depth_fit"]`` with the
        mapping used and, when estimated, how well it fits.

    Raises
    ------
    ReaderError
        No PNGs, a PNG that is damaged, not 16-bit greyscale, or of another size, a skeleton
        whose frame count differs.
    ValueError
        Inconsistent parameters (e.g. a PNG larger than the full frame).
    """
    fit = fit or DepthFitParams()
    root, pngs = png_files(Path(folder))
    heads = []
    for p in pngs:
        with open(p, "rb") as fh:
            heads.append((p.name, fh.read(33)))
    check_png_heads(heads, str(root))
    first = read_depth_png(pngs[0])
    h, w = first.shape
    frames = np.empty((len(pngs), h, w), dtype=np.uint16)
    frames[0] = first
    for i, p in enumerate(pngs[1:], start=1):
        a = read_depth_png(p)
        if a.shape != (h, w):
            raise ReaderError(str(p), f"is {a.shape[1]}x{a.shape[0]} pixels while {pngs[0].name} is {w}x{h}; "
                                      "every frame of a sequence must have the same size", frame=i)
        frames[i] = a
    F = len(pngs)
    sk, screen = _load_skeleton(skeleton, F, root)
    info: dict[str, Any] = {"format": "depth_sequence", "png_size": [int(w), int(h)],
                            "frames": [p.name for p in pngs], "skeleton": None if sk is None else sk.source}

    # camera
    if intrinsics is not None:
        cam = DepthCamera.from_intrinsics(intrinsics)
        info["camera"] = "given"
    elif screen is not None and sk is not None:
        cf = fit_camera(screen, sk.joints, sk.valid)
        cam = DepthCamera(width=cf["width"], height=cf["height"], fx=cf["fx"], fy=cf["fy"], cx=cf["cx"], cy=cf["cy"])
        info["camera"] = "fitted from the screen-space skeleton"
        info["camera_fit"] = cf
    elif (w, h) in ((640, 480), (320, 240)):
        cam = DepthCamera.kinect_v1(f"{w}x{h}")
        info["camera"] = f"Kinect v1 {w}x{h} default"
    else:
        raise ValueError(f"{root}: the PNGs are {w}x{h}, not a full Kinect frame, and there is no skeleton to fit "
                         "the camera from; give intrinsics= (fx, fy, cx, cy, width, height) and crop_x=")
    if w > cam.width or h > cam.height:
        raise ValueError(f"the PNGs ({w}x{h}) are larger than the camera frame ({cam.width}x{cam.height}); check intrinsics")

    # crop
    uv = project_joints(cam, sk.joints) if sk is not None else None
    if crop_x is None or crop_y is None:
        if sk is not None and (w < cam.width or h < cam.height):
            fx_, fy_, score = fit_crop(frames > 0, uv, sk.valid, (cam.width, cam.height), fit.max_crop_search_px)
            info["crop_fit_mean_outside_px"] = score
            crop_x = fx_ if crop_x is None else crop_x
            crop_y = fy_ if crop_y is None else crop_y
            info["crop"] = "fitted: joints inside the silhouettes"
        else:
            crop_x, crop_y = crop_x or 0, crop_y or 0
            info["crop"] = "none" if (w, h) == (cam.width, cam.height) else "given or 0"
    crop_x, crop_y = int(crop_x), int(crop_y)
    if not (0 <= crop_x <= cam.width - w and 0 <= crop_y <= cam.height - h):
        raise ValueError(f"crop_x={crop_x}, crop_y={crop_y} put the {w}x{h} PNGs outside the {cam.width}x{cam.height} "
                         f"frame; use 0 <= crop_x <= {cam.width - w} and 0 <= crop_y <= {cam.height - h}")
    info["crop_x"], info["crop_y"] = crop_x, crop_y

    # depth mapping
    inside = None
    if sk is not None:
        fi, ji, vals, inside = values_at(frames, uv, sk.valid, (crop_x, crop_y), fit.window_px)
        present = sk.valid[:, None] & (sk.joint_conf > 0)
        info["joints_inside_silhouette"] = float(inside[present].mean()) if present.any() else 0.0
    if depth_scale is None or depth_offset is None:
        if sk is not None and inside is not None and len(vals) >= 3:
            use = np.ones(len(vals), dtype=bool)
            if fit.tracked_only:
                tracked = sk.joint_conf[fi, ji] == 2
                if tracked.sum() >= fit.min_joints:
                    use = tracked
            df = fit_depth_mapping(vals[use], sk.joints[fi[use], ji[use], 2], fit)
            df["joints_used"] = "tracked" if not use.all() else "all"
            depth_scale = df["scale"] if depth_scale is None else depth_scale
            depth_offset = df["offset"] if depth_offset is None else depth_offset
            info["depth_mapping"] = "fitted: joints behind the surface they project to"
            info["depth_fit_residuals"] = df
            info["fit_params"] = asdict(fit)
        else:
            depth_scale = 0.001 if depth_scale is None else depth_scale
            depth_offset = 0.0 if depth_offset is None else depth_offset
            info["depth_mapping"] = "given or millimetres"
    depth_scale, depth_offset = float(depth_scale), float(depth_offset)
    if not (np.isfinite(depth_scale) and depth_scale > 0 and np.isfinite(depth_offset)):
        raise ValueError(f"depth_scale must be positive and finite and depth_offset finite, got {depth_scale}, {depth_offset}")
    info["depth_scale"], info["depth_offset"] = depth_scale, depth_offset
    if sk is not None and inside is not None and len(vals):
        surface = depth_scale * vals + depth_offset
        behind = sk.joints[fi, ji, 2] - surface
        info["joint_minus_surface_m"] = {"median": float(np.median(behind)),
                                         "p10": float(np.quantile(behind, 0.1)),
                                         "p90": float(np.quantile(behind, 0.9))}

    # clouds
    clouds = []
    vs, us = np.mgrid[0:h, 0:w]
    for f in range(F):
        m = frames[f] > 0
        z = depth_scale * frames[f][m].astype(np.float64) + depth_offset
        clouds.append(cam.deproject_pixels(us[m] + crop_x, vs[m] + crop_y, z))
    offsets = np.zeros(F + 1, dtype=np.int64)
    offsets[1:] = np.cumsum([len(c) for c in clouds])
    points = np.concatenate(clouds).astype(np.float32)
    if not np.isfinite(points).all():
        raise ValueError("the depth mapping gives non-finite points; check depth_scale and depth_offset")

    if sk is not None:
        out = sk.replace(points=points, point_offsets=offsets, colors=None, intrinsics=cam.intrinsics,
                         name=name or sk.name, source=str(root),
                         fps=float(fps) if fps else sk.fps,
                         meta={**sk.meta, "depth_fit": info})
        if fps:
            out = out.replace(timestamps_us=np.round(np.arange(F) * (1e6 / float(fps))).astype(np.int64))
    else:
        rate = float(fps) if fps else 30.0
        out = Motion.from_joints(np.zeros((F, 20, 3), np.float32), rate, name=name or root.name,
                                 valid=np.zeros(F, bool), points=points, point_offsets=offsets,
                                 intrinsics=cam.intrinsics, sensor="depth", source=str(root),
                                 meta={"depth_fit": info})
    out.validate()
    return out
