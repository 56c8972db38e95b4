"""A folder of 16-bit PNG depth frames (+ an optional skeleton) read as a Motion with clouds.

Frames are the folder's ``*.png`` files in natural name order (``2.png`` before ``10.png``),
one per frame, all the same size, 16-bit greyscale; 0 means "no data".  Depth in metres is
``depth_scale * value + depth_offset`` (default: millimetres, ``0.001 * value``), pixel
(u, v) of a PNG is pixel (u + crop_x, v + crop_y) of the sensor's full frame, and points are
deprojected with the camera model of :mod:`kinegraph.motion.camera` (Kinect skeleton space:
y up, z away, x to the sensor's left).

When the mapping is not given it is estimated from a skeleton of the same capture, as for
MSR Action3D, whose segmented depth PNGs (DepthMapToolbox) come without units or crop:

1. **camera** from the ``*_skeleton.txt`` (u, v, depth) <-> ``*_skeleton3D.txt`` (x, y, z)
   correspondences: u = fx x/z + cx and v = -fy y/z + cy by least squares;
2. **crop** (``crop_x``, ``crop_y``): the offset that puts the projected joints inside the
   silhouettes (least mean distance outside, searched over whole pixels);
3. **depth scale and offset**: a robust (soft-L1) line through (PNG value at the joint's
   pixel, joint z - ``joint_behind_surface_m``) over the tracked joints (confidence 2): Kinect
   places joints inside the body, a few centimetres behind the surface they project to.
   (On MSR Action3D the inferred HipCenter and Spine sit about 20 cm behind the surface.)

How well it fits (reprojection residual in pixels, depth residual in metres, share of joints
inside the silhouette and behind the surface) goes into ``meta["depth_fit"]``.
"""

from __future__ import annotations

import os
import re
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from kinegraph.motion.camera import DepthCamera
from kinegraph.motion.io import budget
from kinegraph.motion.io.errors import ReaderError
from kinegraph.motion.types import Motion

#: PNG modes Pillow uses for 16-bit greyscale images.
_MODES_16 = ("I;16", "I;16B", "I;16L", "I;16N")
#: Most frames accepted in one folder (10 minutes at 30 fps).
MAX_DEPTH_FRAMES = 18_000
#: Most pixels of one depth frame (4096 x 4096; depth cameras give at most about 1024 x 1024).
MAX_FRAME_PIXELS = 4096 * 4096
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: channels per PNG colour type (greyscale, RGB, palette, greyscale + alpha, RGBA)
_PNG_CHANNELS = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}


def png_size(head: bytes, source: str) -> tuple[int, int]:
    """(width, height) from the first 33 bytes of a PNG (signature and IHDR), before decoding it.

    Raises ``ReaderError`` for a file that is no PNG and ``BudgetError`` (413) for a frame of
    more than ``MAX_FRAME_PIXELS`` pixels.
    """
    if len(head) < 33 or not head.startswith(_PNG_SIGNATURE) or head[12:16] != b"IHDR":
        raise ReaderError(source, "not a PNG image (no PNG signature and IHDR header); a depth frame is a 16-bit PNG")
    w, h = int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
    depth, colour = head[24], head[25]
    if colour not in _PNG_CHANNELS or depth not in (1, 2, 4, 8, 16):
        raise ReaderError(source, f"a PNG with a damaged header (bit depth {depth}, colour type {colour})")
    if w * h > MAX_FRAME_PIXELS:
        raise budget.BudgetError(source, f"is {w}x{h} pixels, more than the {MAX_FRAME_PIXELS:,} pixels a depth frame "
                                         f"may have (depth cameras give at most about 1024x1024)")
    return w, h


def depth_bytes(frames: int, w: int, h: int) -> int:
    """Memory ``load_depth_sequence`` takes for ``frames`` frames of ``w`` x ``h`` pixels: the uint16
    frames and their masks held at once, one frame being decoded (Pillow's image and its array, up
    to 4 bytes a pixel each) and the distance maps of up to 30 sampled frames (float64)."""
    return frames * w * h * 3 + 2 * w * h * 4 + min(frames, 30) * w * h * 8


def check_png_heads(heads: list[tuple[str, bytes]], source: str) -> None:
    """Refuse a sequence whose frames (name, first 33 bytes) would decode past the budget."""
    sizes = [png_size(head, f"{source}: {name}" if name != source else source) for name, head in heads]
    if sizes:
        w, h = max(sizes, key=lambda s: s[0] * s[1])
        budget.check(source, f"{len(sizes)} PNG depth frames of {w}x{h} pixels", depth_bytes(len(sizes), w, h))


@dataclass(frozen=True)
class DepthFitParams:
    """How ``load_depth_sequence`` estimates the PNG-to-metres mapping from a skeleton."""

    joint_behind_surface_m: float = 0.05  # m; Kinect joints sit inside the body, this far behind its surface
    window_px: int = 1  # half-size of the window whose median PNG value is read at a joint
    robust_scale_m: float = 0.03  # m; residual beyond which the depth fit down-weights a joint (soft L1)
    max_crop_search_px: int = 400  # widest crop offset searched
    tracked_only: bool = True  # fit depth on tracked joints (conf 2) only; inferred ones are the sensor's guesses
    min_joints: int = 30  # fewer tracked joints than this inside the silhouettes: fit on all joints


def _natural_key(p: Path) -> list[Any]:
    return [int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", p.name)]


def _png_files(folder: Path) -> tuple[Path, list[Path]]:
    if not folder.exists():
        raise FileNotFoundError(f"{folder}: no such folder")
    if not folder.is_dir():
        raise ReaderError(str(folder), "is not a folder; pass the folder that holds the PNG depth frames")
    pngs = sorted((q for q in folder.iterdir() if q.is_file() and q.suffix.lower() == ".png"), key=_natural_key)
    if not pngs:
        subs = [d for d in folder.iterdir() if d.is_dir() and any(q.suffix.lower() == ".png" for q in d.iterdir())]
        if len(subs) == 1:
            return _png_files(subs[0])
        raise ReaderError(str(folder), "holds no .png depth frames; pass the folder of 16-bit PNG frames")
    if len(pngs) > MAX_DEPTH_FRAMES:
        raise ReaderError(str(folder), f"{len(pngs)} PNG frames is more than the limit of {MAX_DEPTH_FRAMES}; split the take")
    return folder, pngs


def read_depth_png(path: str | os.PathLike) -> np.ndarray:
    """One 16-bit greyscale PNG depth frame.

    Returns
    -------
    ndarray of shape (H, W), uint16
        Raw values; 0 means no data.

    Raises
    ------
    ReaderError
        Not a PNG, truncated, or not 16-bit greyscale.
    """
    from PIL import Image, UnidentifiedImageError

    p = Path(path)
    try:
        with open(p, "rb") as fh:
            png_size(fh.read(33), str(p))
        with Image.open(p) as im:
            if im.format != "PNG":
                raise ReaderError(str(p), f"is a {im.format} image, expected a 16-bit greyscale PNG depth frame")
            if im.mode not in _MODES_16 and im.mode != "I":
                raise ReaderError(str(p), f"is a {im.mode} PNG; a depth frame must be 16-bit greyscale "
                                          "(save it with cv2.imwrite of a uint16 array)")
            a = np.array(im)
    except ReaderError:
        raise
    except Image.DecompressionBombError as exc:
        raise budget.BudgetError(str(p), f"refused by the image decoder as a decompression bomb ({exc})") from None
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as exc:
        raise ReaderError(str(p), f"not a readable PNG ({exc}); the file is damaged or of another kind") from None
    if a.ndim != 2:
        raise ReaderError(str(p), f"has shape {a.shape}; a depth frame is a single-channel image")
    if a.dtype != np.uint16:
        if a.min() < 0 or a.max() > 65535:
            raise ReaderError(str(p), "values outside 0..65535: not a 16-bit depth frame")
        a = a.astype(np.uint16)
    return a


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


# ---------------------------------------------------------------------------- fitting
def fit_camera(screen: np.ndarray, world: np.ndarray, valid: np.ndarray) -> dict[str, float]:
    """Pinhole intrinsics from screen-space and camera-space joints of the same frames.

    Parameters
    ----------
    screen : ndarray of shape (F, J, >=3)
        u, v (pixels) and the sensor's own depth value of each joint.
    world : ndarray of shape (F, J, 3)
        The same joints in metres (Kinect skeleton space).
    valid : ndarray of shape (F,), bool

    Returns
    -------
    dict
        ``fx, fy, cx, cy`` (pixels), ``width, height`` (the full frame: twice the principal
        point, rounded), ``rms_px`` and ``max_px`` reprojection residuals, ``depth_units_per_m``
        and ``depth_units_offset`` of the screen file's depth column, ``n`` correspondences.
    """
    w = world[valid].reshape(-1, 3).astype(np.float64)
    s = screen[valid].reshape(-1, screen.shape[-1]).astype(np.float64)
    ok = (w[:, 2] > 0.1) & np.isfinite(w).all(axis=1) & np.isfinite(s[:, :3]).all(axis=1)
    w, s = w[ok], s[ok]
    if len(w) < 6:
        raise ValueError(f"only {len(w)} joint correspondences; the camera fit needs at least 6")
    ones = np.ones(len(w))
    (fx, cx), *_ = np.linalg.lstsq(np.stack([w[:, 0] / w[:, 2], ones], 1), s[:, 0], rcond=None)
    (mfy, cy), *_ = np.linalg.lstsq(np.stack([w[:, 1] / w[:, 2], ones], 1), s[:, 1], rcond=None)
    (ku, ko), *_ = np.linalg.lstsq(np.stack([w[:, 2], ones], 1), s[:, 2], rcond=None)
    ru = fx * w[:, 0] / w[:, 2] + cx - s[:, 0]
    rv = mfy * w[:, 1] / w[:, 2] + cy - s[:, 1]
    r = np.hypot(ru, rv)
    return {"fx": float(fx), "fy": float(-mfy), "cx": float(cx), "cy": float(cy),
            "width": int(2 * round(cx)), "height": int(2 * round(cy)),
            "rms_px": float(np.sqrt(np.mean(r**2))), "max_px": float(r.max()),
            "depth_units_per_m": float(ku), "depth_units_offset": float(ko), "n": int(len(w))}


def _project_joints(cam: DepthCamera, joints: np.ndarray) -> np.ndarray:
    z = np.where(joints[..., 2] > 0.05, joints[..., 2], np.nan)
    u = cam.fx * joints[..., 0] / z + cam.cx
    v = -cam.fy * joints[..., 1] / z + cam.cy
    return np.stack([u, v], axis=-1)


def fit_crop(masks: np.ndarray, uv: np.ndarray, valid: np.ndarray, full: tuple[int, int], max_px: int) -> tuple[int, int, float]:
    """Offset (crop_x, crop_y) of the PNGs in the full frame that puts the joints inside the silhouettes.

    Parameters
    ----------
    masks : ndarray of shape (F, h, w), bool
        Pixels with depth.
    uv : ndarray of shape (F, J, 2)
        Joints projected into the full frame (NaN where unknown).
    valid : ndarray of shape (F,), bool
    full : (width, height) of the full frame.

    Returns
    -------
    crop_x, crop_y : int
    mean_outside_px : float
        Mean distance of the joints from the silhouette at that offset (0 = all inside).
    """
    from scipy.ndimage import distance_transform_edt

    F, h, w = masks.shape
    frames = np.flatnonzero(valid & masks.any(axis=(1, 2)))
    if len(frames) == 0:
        raise ValueError("no frame has both a skeleton and depth pixels; cannot place the crop")
    frames = frames[:: max(1, len(frames) // 30)]
    dist = np.stack([distance_transform_edt(~masks[f]) for f in frames])
    pts = uv[frames]
    good = np.isfinite(pts).all(axis=-1)
    # the crop lies inside the full frame: 0 <= crop_x <= width - w (and likewise for rows)
    xs = range(0, min(max_px, full[0] - w) + 1)
    ys = range(0, min(max_px, full[1] - h) + 1)
    fi = np.repeat(np.arange(len(frames))[:, None], pts.shape[1], axis=1)[good]
    pu, pv = pts[..., 0][good], pts[..., 1][good]
    best = (np.inf, 0, 0)
    far = float(max(h, w))
    for cy in ys:
        vv = np.round(pv - cy).astype(np.int64)
        okv = (vv >= 0) & (vv < h)
        for cx in xs:
            uu = np.round(pu - cx).astype(np.int64)
            ok = okv & (uu >= 0) & (uu < w)
            d = np.full(len(pu), far)
            d[ok] = dist[fi[ok], vv[ok], uu[ok]]
            score = float(d.mean())
            if score < best[0]:
                best = (score, cx, cy)
    return int(best[1]), int(best[2]), float(best[0])


def fit_depth_mapping(values: np.ndarray, joint_z: np.ndarray, params: DepthFitParams) -> dict[str, float]:
    """Robust line z_surface = scale * value + offset through the joints' PNG values.

    Parameters
    ----------
    values : ndarray of shape (Q,)
        PNG value at each joint's pixel.
    joint_z : ndarray of shape (Q,)
        The joint's depth in metres.

    Returns
    -------
    dict
        ``scale``, ``offset`` and the residuals of ``joint_z - behind - surface``: ``median_abs_m``,
        ``p90_abs_m``, ``rms_m``, and ``behind_share`` (joints at or behind their surface).
    """
    from scipy.optimize import least_squares

    v = np.asarray(values, dtype=np.float64)
    z = np.asarray(joint_z, dtype=np.float64) - params.joint_behind_surface_m
    if len(v) < 3 or np.ptp(v) <= 0:
        raise ValueError(f"the depth fit needs joints over at least two PNG values, got {len(v)} joints")
    A = np.stack([v, np.ones_like(v)], axis=1)
    x0, *_ = np.linalg.lstsq(A, z, rcond=None)
    res = least_squares(lambda x: A @ x - z, x0, loss="soft_l1", f_scale=params.robust_scale_m)
    scale, offset = map(float, res.x)
    r = z - (scale * v + offset)
    return {"scale": scale, "offset": offset, "median_abs_m": float(np.median(np.abs(r))),
            "p90_abs_m": float(np.quantile(np.abs(r), 0.9)), "rms_m": float(np.sqrt(np.mean(r**2))),
            "behind_share": float(np.mean(r + params.joint_behind_surface_m >= 0)), "n": int(len(v))}


def _values_at(frames: np.ndarray, uv: np.ndarray, valid: np.ndarray, crop: tuple[int, int], win: int
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """PNG value (window median of nonzero pixels) at each projected joint inside a silhouette.

    Returns frame index, joint index, value, and the (F, J) inside mask.
    """
    F, h, w = frames.shape
    J = uv.shape[1]
    inside = np.zeros((F, J), dtype=bool)
    fs, js, vals = [], [], []
    for f in np.flatnonzero(valid):
        for j in range(J):
            u, v = uv[f, j]
            if not (np.isfinite(u) and np.isfinite(v)):
                continue
            ui, vi = int(round(u)) - crop[0], int(round(v)) - crop[1]
            if not (0 <= ui < w and 0 <= vi < h) or frames[f, vi, ui] == 0:
                continue
            inside[f, j] = True
            patch = frames[f, max(0, vi - win) : vi + win + 1, max(0, ui - win) : ui + win + 1]
            fs.append(f)
            js.append(j)
            vals.append(float(np.median(patch[patch > 0])))
    return np.array(fs, dtype=np.int64), np.array(js, dtype=np.int64), np.array(vals), inside


# ---------------------------------------------------------------------------- the reader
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
    root, pngs = _png_files(Path(folder))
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
    uv = _project_joints(cam, sk.joints) if sk is not None else None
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
        fi, ji, vals, inside = _values_at(frames, uv, sk.valid, (crop_x, crop_y), fit.window_px)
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
