"""The PNG-to-camera mapping of a depth sequence estimated from a skeleton of the same capture (``depth_sequence``).

As for MSR Action3D, whose segmented depth PNGs (DepthMapToolbox) come without units or crop:

1. **camera** from the ``*_skeleton.txt`` (u, v, depth) <-> ``*_skeleton3D.txt`` (x, y, z)
   correspondences: u = fx x/z + cx and v = -fy y/z + cy by least squares (``fit_camera``);
2. **crop** (``crop_x``, ``crop_y``): the offset that puts the projected joints inside the
   silhouettes (least mean distance outside, searched over whole pixels; ``fit_crop``);
3. **depth scale and offset**: a robust (soft-L1) line through (PNG value at the joint's
   pixel, joint z - ``joint_behind_surface_m``) over the tracked joints (confidence 2): Kinect
   places joints inside the body, a few centimetres behind the surface they project to
   (``fit_depth_mapping``, with the values read by ``values_at``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinegraph.motion.camera import DepthCamera


@dataclass(frozen=True)
class DepthFitParams:
    """How ``load_depth_sequence`` estimates the PNG-to-metres mapping from a skeleton."""

    joint_behind_surface_m: float = 0.05  # m; Kinect joints sit inside the body, this far behind its surface
    window_px: int = 1  # half-size of the window whose median PNG value is read at a joint
    robust_scale_m: float = 0.03  # m; residual beyond which the depth fit down-weights a joint (soft L1)
    max_crop_search_px: int = 400  # widest crop offset searched
    tracked_only: bool = True  # fit depth on tracked joints (conf 2) only; inferred ones are the sensor's guesses
    min_joints: int = 30  # fewer tracked joints than this inside the silhouettes: fit on all joints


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


def project_joints(cam: DepthCamera, joints: np.ndarray) -> np.ndarray:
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


def values_at(frames: np.ndarray, uv: np.ndarray, valid: np.ndarray, crop: tuple[int, int], win: int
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
