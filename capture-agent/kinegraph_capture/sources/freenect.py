"""Kinect v1 (Xbox 360) through Debian's libfreenect (``apt-get install libfreenect0.5``), no OpenNI2 driver.

The library is loaded with ctypes (``libfreenect.so.0.5``; ``KINEGRAPH_FREENECT_LIB`` names another
build). Its asynchronous API runs in an event thread; each depth callback becomes a :class:`Frame`
with the latest colour image.

Depth, registered to the colour camera, in millimetres, two ways:

* **registered mode** (``FREENECT_DEPTH_REGISTERED``) when the library offers it, as libfreenect does
  with a real device: libfreenect converts and registers with the device's factory calibration;
* **11-bit mode** otherwise (fakenect offers only this one): the raw disparity is converted with
  libfreenect's own formula (``freenect_raw_to_mm`` in its ``registration.c``) and reprojected into
  the colour camera here (pinhole depth and colour cameras, a horizontal baseline), with the
  typical Kinect v1 values of :class:`FreenectCalibration` (``KINEGRAPH_FREENECT_CALIBRATION``: a
  JSON file overriding any of its fields).

Either way the frame is the colour camera's 640x480 grid and the intrinsics are the colour camera's.

**fakenect** (``fakenect:<dump folder>``): Debian's package also ships fakenect, a drop-in
``libfreenect.so`` (``/usr/lib/<arch>-linux-gnu/fakenect/``) that replays a dump folder
(``FAKENECT_PATH``): ``INDEX.txt`` lists one file a line, named ``TYPE-SECONDS-TIMESTAMP.ext``
(``d`` depth: a ``P5 640 480 65535`` header line and 640x480 native-endian uint16 11-bit
disparities; ``r`` colour: ``P6 640 480 255`` and 640x480x3 RGB; ``a`` accelerometer: the 12-byte
``freenect_raw_tilt_state``), replayed at the pace of the SECONDS in the names. fakenect keeps its
position in a global and calls ``exit()`` on a missing file, so the folder is checked before it is
loaded and one process replays one dump.
"""

from __future__ import annotations

import ctypes
import glob
import json
import os
import queue
import re
import threading
import time
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

import numpy as np

from ..frames import DeviceInfo, Frame
from ..intrinsics import Intrinsics
from .base import EndOfStream, Source, SourceError, offer

W, H = 640, 480
DEPTH_BYTES = W * H * 2
RGB_BYTES = W * H * 3
NO_RAW = 2047                 # libfreenect's "no depth" disparity
RES_MEDIUM = 1
VIDEO_RGB = 0
DEPTH_11BIT, DEPTH_REGISTERED = 0, 4
DEVICE_MOTOR, DEVICE_CAMERA = 0x01, 0x02
COUNTS_PER_G = 819.0
GRAVITY = 9.80665


@dataclass(frozen=True)
class FreenectCalibration:
    """Typical Kinect v1 values (a real device's own are used by libfreenect in registered mode).

    ``const_shift``, ``reference_distance`` (mm), ``reference_pixel_size`` (mm) and
    ``dcmos_emitter_dist`` (cm) are the zero-plane values of libfreenect's ``freenect_raw_to_mm``;
    the depth camera's focal length follows from them (``reference_distance / (2 *
    reference_pixel_size)`` = 575.8 px, libfreenect's ``freenect_camera_to_world``). The colour
    camera: pinhole ``rgb_f`` px, centre ``rgb_cx, rgb_cy``; it sits ``baseline_m`` to the depth
    camera's right (x in the image's direction).
    """

    const_shift: float = 200.0
    reference_distance: float = 120.0
    reference_pixel_size: float = 0.1042
    dcmos_emitter_dist: float = 7.5
    depth_cx: float = 320.0
    depth_cy: float = 240.0
    rgb_f: float = 525.0
    rgb_cx: float = 319.5
    rgb_cy: float = 239.5
    baseline_m: float = 0.025

    @property
    def depth_f(self) -> float:
        return self.reference_distance / (2.0 * self.reference_pixel_size)

    def rgb_intrinsics(self) -> Intrinsics:
        return Intrinsics(self.rgb_f, self.rgb_f, self.rgb_cx, self.rgb_cy, W, H)

    @classmethod
    def load(cls) -> "FreenectCalibration":
        """The defaults, overridden by the JSON file named by ``KINEGRAPH_FREENECT_CALIBRATION``."""
        path = os.environ.get("KINEGRAPH_FREENECT_CALIBRATION")
        if not path:
            return cls()
        try:
            d = json.loads(Path(path).read_text())
        except (OSError, ValueError) as exc:
            raise SourceError(f"KINEGRAPH_FREENECT_CALIBRATION={path}: not a readable JSON file: {exc}") from exc
        known = {f.name for f in fields(cls)}
        bad = sorted(set(d) - known) if isinstance(d, dict) else ["(not an object)"]
        if bad:
            raise SourceError(f"{path}: unknown calibration fields {bad}; known: {sorted(known)}")
        return replace(cls(), **{k: float(v) for k, v in d.items()})

    def to_dict(self) -> dict:
        return asdict(self)


def raw_to_mm_table(cal: FreenectCalibration) -> np.ndarray:
    """Millimetres of each 11-bit disparity (2048 entries, 0 where there is no depth).

    libfreenect's ``freenect_raw_to_mm``: ``parameter_coefficient`` 4, ``shift_scale`` 10,
    ``S2D_CONST_OFFSET`` 0.375, ``pixel_size_factor`` 1.
    """
    raw = np.arange(2048, dtype=np.float64)
    fixed_ref_x = (raw - 4.0 * cal.const_shift) / 4.0 - 0.375
    metric = fixed_ref_x * cal.reference_pixel_size
    with np.errstate(divide="ignore", invalid="ignore"):
        mm = 10.0 * (metric * cal.reference_distance / (cal.dcmos_emitter_dist - metric) + cal.reference_distance)
    mm = np.where(np.isfinite(mm) & (mm > 0) & (mm < 10000) & (metric < cal.dcmos_emitter_dist), mm, 0)
    mm[NO_RAW] = 0
    return np.round(mm).astype(np.uint16)


def register_depth(depth_mm: np.ndarray, cal: FreenectCalibration) -> np.ndarray:
    """Depth seen by the depth camera, reprojected onto the colour camera's grid (nearest wins).

    Parameters
    ----------
    depth_mm : ndarray of shape (480, 640), uint16
        Depth-camera image in millimetres, 0 where unknown.

    Returns
    -------
    ndarray of shape (480, 640), uint16
        Depth on the colour grid; 0 where no depth pixel lands (occlusion shadows).
    """
    v, u = np.nonzero(depth_mm)
    z = depth_mm[v, u].astype(np.float32)
    zm = z / 1000.0
    f = np.float32(cal.depth_f)
    x = (u.astype(np.float32) - np.float32(cal.depth_cx)) * zm / f - np.float32(cal.baseline_m)
    y = (v.astype(np.float32) - np.float32(cal.depth_cy)) * zm / f
    ur = np.rint(x * np.float32(cal.rgb_f) / zm + np.float32(cal.rgb_cx)).astype(np.int64)
    vr = np.rint(y * np.float32(cal.rgb_f) / zm + np.float32(cal.rgb_cy)).astype(np.int64)
    ok = (ur >= 0) & (ur < W) & (vr >= 0) & (vr < H)
    out = np.full(H * W, 65535, np.uint16)
    np.minimum.at(out, vr[ok] * W + ur[ok], z[ok].astype(np.uint16))
    out[out == 65535] = 0
    return out.reshape(H, W)


# -- the library ---------------------------------------------------------------------------------
class _FrameMode(ctypes.Structure):
    _fields_ = [("reserved", ctypes.c_uint32), ("resolution", ctypes.c_int32), ("format", ctypes.c_int32),
                ("bytes", ctypes.c_int32), ("width", ctypes.c_int16), ("height", ctypes.c_int16),
                ("data_bits_per_pixel", ctypes.c_int8), ("padding_bits_per_pixel", ctypes.c_int8),
                ("framerate", ctypes.c_int8), ("is_valid", ctypes.c_int8)]


class _TiltState(ctypes.Structure):
    _fields_ = [("accelerometer_x", ctypes.c_int16), ("accelerometer_y", ctypes.c_int16),
                ("accelerometer_z", ctypes.c_int16), ("tilt_angle", ctypes.c_int8), ("tilt_status", ctypes.c_int32)]


_CB = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_uint32)
_libs: dict[str, ctypes.CDLL] = {}
_fakenect_used = False


def _arch_dirs() -> list[str]:
    return sorted(glob.glob("/usr/lib/*-linux-gnu")) + ["/usr/lib", "/usr/local/lib"]


def library_path(fake: bool) -> str:
    """Where libfreenect (or fakenect's drop-in) is; :class:`SourceError` saying what to install."""
    env = os.environ.get("KINEGRAPH_FAKENECT_LIB" if fake else "KINEGRAPH_FREENECT_LIB")
    if env:
        if not os.path.isfile(env):
            raise SourceError(f"{'KINEGRAPH_FAKENECT_LIB' if fake else 'KINEGRAPH_FREENECT_LIB'}={env} does not exist")
        return env
    sub = "fakenect/" if fake else ""
    for d in _arch_dirs():
        for name in ("libfreenect.so.0.5", "libfreenect.so"):
            p = os.path.join(d, sub + name)
            if os.path.isfile(p):
                return p
    raise SourceError(("fakenect's" if fake else "libfreenect's") + " libfreenect.so was not found: "
                      "apt-get install libfreenect0.5 (Debian's package brings both)")


def _load(path: str) -> ctypes.CDLL:
    if path in _libs:
        return _libs[path]
    try:
        lib = ctypes.CDLL(path)
    except OSError as exc:
        raise SourceError(f"cannot load {path}: {exc}") from exc
    vp = ctypes.c_void_p
    lib.freenect_init.argtypes = [ctypes.POINTER(vp), vp]
    lib.freenect_shutdown.argtypes = [vp]
    lib.freenect_num_devices.argtypes = [vp]
    lib.freenect_select_subdevices.argtypes = [vp, ctypes.c_int]
    lib.freenect_select_subdevices.restype = None
    lib.freenect_open_device.argtypes = [vp, ctypes.POINTER(vp), ctypes.c_int]
    lib.freenect_close_device.argtypes = [vp]
    lib.freenect_get_depth_mode_count.argtypes = []
    lib.freenect_get_depth_mode.argtypes = [ctypes.c_int]
    lib.freenect_get_depth_mode.restype = _FrameMode
    lib.freenect_get_video_mode_count.argtypes = []
    lib.freenect_get_video_mode.argtypes = [ctypes.c_int]
    lib.freenect_get_video_mode.restype = _FrameMode
    lib.freenect_set_depth_mode.argtypes = [vp, _FrameMode]
    lib.freenect_set_video_mode.argtypes = [vp, _FrameMode]
    lib.freenect_set_depth_callback.argtypes = [vp, _CB]
    lib.freenect_set_depth_callback.restype = None
    lib.freenect_set_video_callback.argtypes = [vp, _CB]
    lib.freenect_set_video_callback.restype = None
    for fn in ("freenect_start_depth", "freenect_start_video", "freenect_stop_depth", "freenect_stop_video",
               "freenect_update_tilt_state"):
        getattr(lib, fn).argtypes = [vp]
    lib.freenect_process_events.argtypes = [vp]
    lib.freenect_get_tilt_state.argtypes = [vp]
    lib.freenect_get_tilt_state.restype = ctypes.POINTER(_TiltState)
    lib.freenect_get_tilt_degs.argtypes = [ctypes.POINTER(_TiltState)]
    lib.freenect_get_tilt_degs.restype = ctypes.c_double
    _libs[path] = lib
    return lib


_NAME = re.compile(r"^([adr])-([0-9.]+)-([0-9]+)")


def check_dump(folder: str | os.PathLike) -> dict:
    """Check a fakenect dump folder before fakenect reads it (it exits the process on a bad one).

    Returns
    -------
    dict
        ``depth``, ``rgb``, ``accel``: how many files of each kind ``INDEX.txt`` lists.
    """
    folder = Path(folder)
    index = folder / "INDEX.txt"
    if not index.is_file():
        raise SourceError(f"{folder} is not a fakenect dump: {index} is missing (record one with "
                          "fakenect-record, or see capture-agent/README.md for the format)")
    counts = {"depth": 0, "rgb": 0, "accel": 0}
    sizes = {"d": (DEPTH_BYTES, "P5 640 480 65535"), "r": (RGB_BYTES, "P6 640 480 255"), "a": (ctypes.sizeof(_TiltState), None)}
    for n, line in enumerate(index.read_text().splitlines(), 1):
        m = _NAME.match(line)
        if not m:
            raise SourceError(f"{index} line {n}: {line!r} is not TYPE-SECONDS-TIMESTAMP.ext with TYPE a, d or r")
        p = folder / line
        if not p.is_file():
            raise SourceError(f"{index} line {n}: {p} does not exist")
        want, header = sizes[m.group(1)]
        with open(p, "rb") as fh:
            head = fh.readline() if header else b""
        size = p.stat().st_size - len(head)
        if header and head.strip().decode(errors="replace") != header:
            raise SourceError(f"{p}: header {head[:40]!r}, expected {header!r} (640x480 only)")
        if size != want:
            raise SourceError(f"{p}: {size} bytes after the header, expected {want}")
        counts[{"d": "depth", "r": "rgb", "a": "accel"}[m.group(1)]] += 1
    if counts["depth"] == 0:
        raise SourceError(f"{index} lists no depth frame (d-...)")
    return counts


class FreenectSource(Source):
    """A Kinect v1 through libfreenect, or a fakenect dump replayed as one.

    Parameters
    ----------
    index : int
        Which Kinect (``freenect:<index>``).
    dump : path, optional
        A fakenect dump folder: replays it through Debian's fakenect library.
    lossless : bool
        Never drop a frame (replays): the event thread waits for the reader. A live Kinect
        drops frames instead when the reader is behind (the frame numbers show the gap).
    """

    def __init__(self, index: int = 0, *, dump: str | os.PathLike | None = None, lossless: bool | None = None) -> None:
        if index < 0:
            raise SourceError(f"Kinect index must be >= 0, got {index}")
        self.index = index
        self.dump = Path(dump) if dump is not None else None
        self.lossless = (self.dump is not None) if lossless is None else lossless
        self.cal = FreenectCalibration.load()
        self._ctx = self._dev = None
        self._q: queue.Queue = queue.Queue(maxsize=2 if not self.lossless else 8)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._ended = threading.Event()
        self._error: str | None = None
        self._rgb: np.ndarray | None = None
        self._n = 0
        self._t0: float | None = None
        self._counts: dict | None = None

    # -- opening ---------------------------------------------------------------------------
    def open(self) -> DeviceInfo:
        global _fakenect_used
        if self.dump is not None:
            self._counts = check_dump(self.dump)
            if _fakenect_used:
                raise SourceError("fakenect replays one dump per process (its position is a global); "
                                  "run another kinegraph-capture for the next dump")
            os.environ["FAKENECT_PATH"] = str(self.dump.resolve())
            lib = _load(library_path(fake=True))
            _fakenect_used = True
        else:
            lib = _load(library_path(fake=False))
        self._lib = lib
        ctx = ctypes.c_void_p()
        if lib.freenect_init(ctypes.byref(ctx), None) < 0:
            raise SourceError("libfreenect could not start (freenect_init failed): is libusb working?")
        self._ctx = ctx
        lib.freenect_select_subdevices(ctx, DEVICE_MOTOR | DEVICE_CAMERA)
        n = lib.freenect_num_devices(ctx)
        if n <= self.index:
            self.close()
            raise SourceError(f"no Kinect v1 number {self.index}: libfreenect sees {max(n, 0)} (is it plugged in, "
                              "powered by its own adapter, and may this user open it? Debian's udev rule "
                              "gives the plugdev group access)")
        dev = ctypes.c_void_p()
        if lib.freenect_open_device(ctx, ctypes.byref(dev), self.index) < 0:
            self.close()
            raise SourceError(f"libfreenect could not open Kinect {self.index} (used by another program? "
                              "in the plugdev group?)")
        self._dev = dev
        modes = [lib.freenect_get_depth_mode(i) for i in range(lib.freenect_get_depth_mode_count())]
        pick = {m.format: m for m in modes if m.resolution == RES_MEDIUM and m.is_valid}
        if DEPTH_REGISTERED in pick:
            mode, self.registered_by = pick[DEPTH_REGISTERED], "libfreenect"
        elif DEPTH_11BIT in pick:
            mode, self.registered_by = pick[DEPTH_11BIT], "agent"
            self._to_mm = raw_to_mm_table(self.cal)
        else:
            self.close()
            raise SourceError("libfreenect offers neither registered nor 11-bit 640x480 depth")
        vmodes = [lib.freenect_get_video_mode(i) for i in range(lib.freenect_get_video_mode_count())]
        vmode = next((m for m in vmodes if m.resolution == RES_MEDIUM and m.format == VIDEO_RGB and m.is_valid), None)
        if vmode is None:
            self.close()
            raise SourceError("libfreenect offers no 640x480 RGB video mode")
        if lib.freenect_set_depth_mode(dev, mode) < 0 or lib.freenect_set_video_mode(dev, vmode) < 0:
            self.close()
            raise SourceError("libfreenect refused the 640x480 depth/RGB modes")
        self._depth_cb, self._video_cb = _CB(self._on_depth), _CB(self._on_video)
        lib.freenect_set_depth_callback(dev, self._depth_cb)
        lib.freenect_set_video_callback(dev, self._video_cb)
        tilt = self._tilt()
        fake = self.dump is not None
        self._info = DeviceInfo(
            kind="fakenect" if fake else "freenect",
            uri=f"fakenect:{self.dump}" if fake else f"freenect:{self.index}",
            name="Kinect v1 (fakenect replay)" if fake else "Kinect v1 (Xbox 360)",
            vendor="Microsoft", sensor="kinect_v1", fps=30.0, intrinsics=self.cal.rgb_intrinsics(),
            has_color=True, joint_set=None, n_frames=self._counts["depth"] if fake else None,
            extra={"mode": f"640x480@30 depth registered by {self.registered_by}", "library": library_path(fake),
                   **tilt})
        return self._info

    def _tilt(self) -> dict:
        """Tilt motor angle and the accelerometer's gravity (m/s^2, device axes), as libfreenect reports."""
        lib = self._lib
        lib.freenect_update_tilt_state(self._dev)
        st = lib.freenect_get_tilt_state(self._dev)
        if not st:
            return {}
        s = st.contents
        acc = [round(a / COUNTS_PER_G * GRAVITY, 3) for a in (s.accelerometer_x, s.accelerometer_y, s.accelerometer_z)]
        return {"tilt_deg": lib.freenect_get_tilt_degs(st), "accel_mps2": acc}

    def tilt(self) -> dict:
        """The latest tilt and accelerometer reading (a replay: the last ``a`` file replayed)."""
        return self._tilt() if self._dev is not None else {}

    # -- callbacks (in the event thread) ---------------------------------------------------------
    def _on_video(self, dev, data, timestamp) -> None:
        self._rgb = np.ctypeslib.as_array(ctypes.cast(data, ctypes.POINTER(ctypes.c_uint8)), shape=(RGB_BYTES,)) \
            .reshape(H, W, 3).copy()

    def _on_depth(self, dev, data, timestamp) -> None:
        raw = np.ctypeslib.as_array(ctypes.cast(data, ctypes.POINTER(ctypes.c_uint16)), shape=(W * H,)).reshape(H, W).copy()
        now = time.monotonic()
        if self._t0 is None:
            self._t0 = now
        item = (self._n, int(round((now - self._t0) * 1e6)), raw, self._rgb)
        self._n += 1
        offer(self._q, item, self._stop, self.lossless)   # a frame dropped shows as a gap in the frame numbers

    def _events(self) -> None:
        lib = self._lib
        try:
            lib.freenect_start_depth(self._dev)
            lib.freenect_start_video(self._dev)
            while not self._stop.is_set():
                if lib.freenect_process_events(self._ctx) < 0:
                    if self.dump is None:
                        self._error = "libfreenect stopped delivering events (USB error or unplugged?)"
                    break
        except Exception as exc:  # pragma: no cover - defensive: a callback raised
            self._error = f"libfreenect event loop failed: {exc}"
        finally:
            self._ended.set()

    # -- reading ---------------------------------------------------------------------------
    def read(self, timeout_s: float = 1.0) -> Frame | None:
        if self._dev is None:
            raise SourceError("FreenectSource is not open; call open() first")
        if self._thread is None:
            self._thread = threading.Thread(target=self._events, name="freenect-events", daemon=True)
            self._thread.start()
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                i, ts, raw, rgb = self._q.get(timeout=min(0.1, max(deadline - time.monotonic(), 0.001)))
                break
            except queue.Empty:
                if self._ended.is_set() and self._q.empty():
                    if self._error:
                        raise SourceError(self._error)
                    raise EndOfStream
                if time.monotonic() >= deadline:
                    return None
        if self.registered_by == "agent":
            depth = register_depth(self._to_mm[np.minimum(raw, 2047)], self.cal)
        else:
            depth = raw
        return Frame(index=i, timestamp_us=ts, depth_mm=depth, color=rgb)

    # -- closing ---------------------------------------------------------------------------
    def close(self) -> None:
        self._stop.set()
        lib = getattr(self, "_lib", None)
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None
        if lib is not None and self._dev is not None:
            try:
                lib.freenect_stop_depth(self._dev)
                lib.freenect_stop_video(self._dev)
                lib.freenect_close_device(self._dev)
            except Exception:
                pass
        self._dev = None
        if lib is not None and self._ctx is not None:
            lib.freenect_shutdown(self._ctx)
        self._ctx = None


def count_devices() -> int:
    """Kinect v1 devices libfreenect sees (:class:`SourceError` when the library is missing)."""
    lib = _load(library_path(fake=False))
    ctx = ctypes.c_void_p()
    if lib.freenect_init(ctypes.byref(ctx), None) < 0:
        raise SourceError("freenect_init failed")
    try:
        lib.freenect_select_subdevices(ctx, DEVICE_MOTOR | DEVICE_CAMERA)
        return max(int(lib.freenect_num_devices(ctx)), 0)
    finally:
        lib.freenect_shutdown(ctx)
