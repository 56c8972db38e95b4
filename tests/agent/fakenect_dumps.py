"""Write libfreenect dumps in fakenect's format (what ``fakenect-record`` writes), for the tests.

A folder with ``INDEX.txt`` (one file name a line) and, per frame, ``r-SECONDS-TS.ppm`` (``P6 640 480
255`` header line, raw RGB), ``d-SECONDS-TS.pgm`` (``P5 640 480 65535`` header line, 640x480
native-endian uint16 11-bit disparities, 2047 = no depth) and optionally ``a-SECONDS-TS.dump`` (the
12-byte ``freenect_raw_tilt_state``). fakenect replays them at the pace of SECONDS.

The scene is rendered twice, as a Kinect v1 sees it: the colour camera's view (colour, and the
ground-truth depth the agent must give back once registered) and the depth camera's view, a
baseline to the side, whose millimetres become disparities through the inverse of libfreenect's
``freenect_raw_to_mm``, written out here from its formula (not the agent's table).
"""

from __future__ import annotations

import struct
import sys
from pathlib import Path

import numpy as np

from kinegraph_capture.intrinsics import Intrinsics
from kinegraph_capture.sources.freenect import FreenectCalibration
from kinegraph_capture.sources.synthetic import SyntheticParams, SyntheticSource, skeleton_at

W, H = 640, 480


def mm_to_raw(depth_mm: np.ndarray, cal: FreenectCalibration) -> np.ndarray:
    """11-bit disparities of millimetre depths (2047 where 0), inverting
    ``mm = 10 (metric ref_dist / (dcmos - metric) + ref_dist)``, ``metric = (raw/4 - const_shift - 0.375) pixel``."""
    d = np.maximum(depth_mm.astype(np.float64), 1.0) / 10.0 - cal.reference_distance
    metric = cal.dcmos_emitter_dist * d / (cal.reference_distance + d)
    raw = 4.0 * (metric / cal.reference_pixel_size + 0.375 + cal.const_shift)
    raw = np.clip(np.rint(raw), 0, 2046)
    return np.where(depth_mm > 0, raw, 2047).astype("<u2")


def write_dump(folder: Path, views: list[tuple[np.ndarray, np.ndarray]], cal: FreenectCalibration, fps: float = 30.0,
               accel_counts: tuple[int, int, int] | None = None, tilt_raw: int = 0) -> Path:
    """Write (depth-camera mm, colour) pairs as a fakenect dump; returns the folder."""
    folder.mkdir(parents=True, exist_ok=True)
    names = []
    t0 = 1_700_000_000.0
    if accel_counts is not None:
        n = f"a-{t0 - 0.01:f}-0.dump"
        (folder / n).write_bytes(struct.pack("<hhhbxi", *accel_counts, tilt_raw, 0))
        names.append(n)
    for i, (depth_mm, rgb) in enumerate(views):
        t = t0 + i / fps
        ts = 1000 + i * 1_000_000 // 30
        rn, dn = f"r-{t:f}-{ts}.ppm", f"d-{t + 0.001:f}-{ts}.pgm"
        (folder / rn).write_bytes(b"P6 640 480 255\n" + np.ascontiguousarray(rgb, np.uint8).tobytes())
        (folder / dn).write_bytes(b"P5 640 480 65535\n" + mm_to_raw(depth_mm, cal).tobytes())
        names += [rn, dn]
    (folder / "INDEX.txt").write_text("\n".join(names) + "\n")
    return folder


def camera_views(cal: FreenectCalibration) -> tuple[Intrinsics, Intrinsics]:
    """Intrinsics of the colour camera and of the depth camera."""
    return (Intrinsics(cal.rgb_f, cal.rgb_f, cal.rgb_cx, cal.rgb_cy, W, H),
            Intrinsics(cal.depth_f, cal.depth_f, cal.depth_cx, cal.depth_cy, W, H))


class _View(SyntheticSource):
    """The synthetic actor seen by one of the Kinect's cameras (no noise; the room is the same
    from both, since the floor and the wall do not change along x)."""

    def __init__(self, k: Intrinsics, shift_x: float) -> None:
        super().__init__(None, SyntheticParams(width=W, height=H, noise_mm=0.0))
        self.open()
        self._k = k
        self._uu, self._vv = np.meshgrid(np.arange(W, dtype=np.float32), np.arange(H, dtype=np.float32))
        self._background = self._render_room()
        self.shift = np.array([shift_x, 0, 0], np.float32)

    def render(self, joints: np.ndarray) -> np.ndarray:
        depth = self._background.copy()
        self._render_person(joints + self.shift, depth)
        return np.clip(depth, 0, 65535).astype(np.uint16)


def synthetic_take(n: int, cal: FreenectCalibration) -> dict:
    """The synthetic actor as a Kinect v1 records it: per frame the depth-camera view (mm), the
    colour image, the ground-truth depth on the colour grid, where the actor is on it, and the
    joints (colour-camera space)."""
    k_rgb, k_ir = camera_views(cal)
    rgb_view, ir_view = _View(k_rgb, 0.0), _View(k_ir, cal.baseline_m)
    p = rgb_view.p
    out = {"ir_mm": [], "rgb": [], "truth_mm": [], "person": [], "joints": []}
    for i in range(n):
        j = skeleton_at(i / 30.0, p)
        truth = rgb_view.render(j)
        shade = np.clip(255 - (truth.astype(np.int32) - 500) // 16, 0, 255).astype(np.uint8)
        out["rgb"].append(np.stack([shade, shade // 2 + 64, 255 - shade], axis=-1))
        out["truth_mm"].append(truth)
        out["person"].append(truth < rgb_view._background - 1.0)
        out["ir_mm"].append(ir_view.render(j))
        out["joints"].append(j)
    return {k: np.stack(v) for k, v in out.items()}


def depth_camera_view(depth_rgb_mm: np.ndarray, cal: FreenectCalibration) -> np.ndarray:
    """What the depth camera sees of a scene given as depth on the colour grid: every colour pixel's
    point, moved to the depth camera a baseline away and splatted over the 2x2 depth pixels around
    its projection (the depth camera's pixels are smaller), nearest wins."""
    v, u = np.nonzero(depth_rgb_mm)
    z = depth_rgb_mm[v, u].astype(np.float64)
    x = (u - cal.rgb_cx) * z / cal.rgb_f + cal.baseline_m * 1000.0
    y = (v - cal.rgb_cy) * z / cal.rgb_f
    ud, vd = x * cal.depth_f / z + cal.depth_cx, y * cal.depth_f / z + cal.depth_cy
    out = np.full(H * W, 65535, np.uint16)
    for du in (0, 1):
        for dv in (0, 1):
            ui, vi = np.floor(ud).astype(np.int64) + du, np.floor(vd).astype(np.int64) + dv
            ok = (ui >= 0) & (ui < W) & (vi >= 0) & (vi < H)
            np.minimum.at(out, vi[ok] * W + ui[ok], z[ok].astype(np.uint16))
    out[out == 65535] = 0
    return out.reshape(H, W)


def write_photo_dump(folder: str, n: int) -> None:
    """Run in the agent's environment (the scene needs OpenCV's GrabCut): the photographed person
    moving sideways (kinegraph_capture.photo) as a Kinect v1 dump of ``n`` frames."""
    from kinegraph_capture.photo import PhotoScene
    cal = FreenectCalibration()
    scene = PhotoScene(cal.rgb_intrinsics())
    views = []
    for i in range(n):
        depth, rgb, _ = scene.frame(i)
        views.append((depth_camera_view(depth, cal), rgb))
    write_dump(Path(folder), views, cal, accel_counts=(0, 819, 0))


def read_dump_frames(dump: str, out: str) -> None:
    """Run in a child process (fakenect replays one dump per process): every frame through
    :class:`FreenectSource` into ``out`` (.npz) with the device description."""
    import json

    from kinegraph_capture.sources.base import EndOfStream
    from kinegraph_capture.sources.freenect import FreenectSource
    src = FreenectSource(dump=dump)
    info = src.open()
    depth, color, index = [], [], []
    try:
        while True:
            try:
                f = src.read(5.0)
            except EndOfStream:
                break
            if f is None:
                raise RuntimeError("no frame within 5 s")
            depth.append(f.depth_mm)
            color.append(f.color if f.color is not None else np.zeros((H, W, 3), np.uint8))
            index.append(f.index)
        tilt = src.tilt()   # the last accelerometer reading replayed
    finally:
        src.close()
    np.savez(out, depth=np.stack(depth), color=np.stack(color), index=np.array(index),
             info=np.array(json.dumps({"kind": info.kind, "sensor": info.sensor, "n_frames": info.n_frames,
                                       "intrinsics": info.intrinsics.to_dict(), "extra": info.extra, "tilt": tilt})))


if __name__ == "__main__":
    if sys.argv[1] == "photo":
        write_photo_dump(sys.argv[2], int(sys.argv[3]))
    else:
        read_dump_frames(sys.argv[1], sys.argv[2])
