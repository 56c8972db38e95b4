"""RGB-D frames of a real person, composed from a photograph (for the tests and ``bench``).

MediaPipe needs a real person in the colour image; no camera is plugged into a test machine. The
photograph is ``ultralytics/assets/bus.jpg`` (810x1080: people standing full length in front of a
bus), which ``make agent`` installs with the ultralytics wheel without its dependencies, never
importing it (``requirements-photos.txt``). scikit-image's ``astronaut`` shows the upper body only.

The man on the left is cut out (GrabCut inside his box, no MediaPipe involved), scaled to
``height_m`` at ``distance_m`` for the given colour intrinsics, and pasted onto a grey room; the
depth is the room (a wall, and a floor the camera looks down at, which meets his shoes) with his
silhouette a rounded body in front of it. Frame ``i`` moves him sideways, ``step_px`` a frame,
back and forth, so that a take of it is a motion.
"""

from __future__ import annotations

import importlib.metadata
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .intrinsics import Intrinsics

#: rows y0:y1, columns x0:x1 of bus.jpg holding the man on the left, head (y 395) to shoes (y 900)
BUS_PERSON = (370, 920, 30, 260)
BUS_PERSON_TOP_FEET = (25, 530)  # his head's top and his soles, in rows of that box
BUS_GRABCUT_RECT = (20, 15, 200, 520)   # x, y, w, h inside the box: surely background outside


def find_photo() -> Path | None:
    """The installed photograph, or None when ``make agent`` has not installed it."""
    try:
        p = Path(importlib.metadata.distribution("ultralytics").locate_file("ultralytics/assets/bus.jpg"))
    except importlib.metadata.PackageNotFoundError:
        return None
    return p if p.is_file() else None


@dataclass(frozen=True)
class SceneParams:
    height_m: float = 1.75       # the man's stature
    distance_m: float = 2.5      # from the camera
    wall_m: float = 4.0
    body_depth_m: float = 0.10   # how much nearer his middle is than his outline
    step_px: int = 3             # sideways movement per frame
    swing_frames: int = 30       # frames of one sideways swing


class PhotoScene:
    """Compose RGB-D frames of the photographed person.

    Parameters
    ----------
    k : Intrinsics
        Of the colour camera (640x480); the depth is on its grid (registered).
    photo : path, optional
        Default :func:`find_photo`.
    """

    def __init__(self, k: Intrinsics, params: SceneParams = SceneParams(), photo: str | Path | None = None) -> None:
        import cv2
        from PIL import Image
        from scipy import ndimage
        photo = Path(photo) if photo is not None else find_photo()
        if photo is None:
            raise FileNotFoundError("no photograph of a person installed: run 'make agent' (it installs "
                                    "ultralytics' assets/bus.jpg, see capture-agent/requirements-photos.txt)")
        self.k, self.p = k, params
        im = np.asarray(Image.open(photo).convert("RGB"))
        y0, y1, x0, x1 = BUS_PERSON
        crop = np.ascontiguousarray(im[y0:y1, x0:x1])
        mask = np.zeros(crop.shape[:2], np.uint8)
        bgd, fgd = np.zeros((1, 65)), np.zeros((1, 65))
        cv2.setRNGSeed(0)
        cv2.grabCut(cv2.cvtColor(crop, cv2.COLOR_RGB2BGR), mask, BUS_GRABCUT_RECT, bgd, fgd, 5, cv2.GC_INIT_WITH_RECT)
        fg = (mask == cv2.GC_FGD) | (mask == cv2.GC_PR_FGD)
        top, feet = BUS_PERSON_TOP_FEET
        px_tall = params.height_m * k.fy / params.distance_m
        s = px_tall / (feet - top)
        w, h = int(round(crop.shape[1] * s)), int(round(crop.shape[0] * s))
        self.rgb = np.asarray(Image.fromarray(crop).resize((w, h), Image.BILINEAR))
        self.mask = np.asarray(Image.fromarray(fg.astype(np.uint8) * 255).resize((w, h), Image.NEAREST)) > 127
        self.mask = ndimage.binary_opening(self.mask, iterations=1)
        dt = ndimage.distance_transform_edt(self.mask)
        self.bulge_mm = (params.body_depth_m * 1000.0 * np.minimum(dt / max(dt.max() * 0.6, 1.0), 1.0)).astype(np.float32)
        # Feet on the floor: the camera's height is that of the soles below its axis.
        self.feet_row = int(round(feet * s))
        v_feet = (k.height - 12)               # soles near the image's bottom
        self.top_row = v_feet - self.feet_row
        self.camera_height_m = (v_feet - k.cy) * params.distance_m / k.fy
        v = np.arange(k.height, dtype=np.float64)[:, None]
        with np.errstate(divide="ignore"):
            z_floor = np.where(v > k.cy, self.camera_height_m * k.fy / (v - k.cy), np.inf)
        self.room_mm = (np.minimum(z_floor, params.wall_m) * np.ones((1, k.width)) * 1000.0).astype(np.float32)
        self.size = (h, w)

    def left_at(self, i: int) -> int:
        """Column of the person's box in frame ``i`` (a triangle wave around the centre)."""
        n = self.p.swing_frames
        phase = i % (2 * n)
        off = phase if phase < n else 2 * n - phase
        return int(self.k.width // 2 - self.size[1] // 2 + (off - n // 2) * self.p.step_px)

    def frame(self, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Depth (mm, uint16), colour (uint8) and the person's mask on the colour grid of frame ``i``."""
        k = self.k
        rgb = np.full((k.height, k.width, 3), 118, np.uint8)
        depth = self.room_mm.copy()
        person = np.zeros((k.height, k.width), bool)
        h, w = self.size
        x0, y0 = self.left_at(i), self.top_row
        ys, xs = slice(max(y0, 0), min(y0 + h, k.height)), slice(max(x0, 0), min(x0 + w, k.width))
        cy, cx = slice(ys.start - y0, ys.stop - y0), slice(xs.start - x0, xs.stop - x0)
        m = self.mask[cy, cx]
        rgb[ys, xs] = np.where(m[..., None], self.rgb[cy, cx], rgb[ys, xs])
        body = self.p.distance_m * 1000.0 - self.bulge_mm[cy, cx]
        depth[ys, xs] = np.where(m, np.minimum(body, depth[ys, xs]), depth[ys, xs])
        person[ys, xs] = m
        return np.clip(depth, 0, 65535).astype(np.uint16), rgb, person
