"""Where skeletons come from, and the refusal when nothing can make one.

Order: the source's own skeleton (synthetic and recorded sources, or NiTE2 inside an OpenNI2
device when libNiTE2 is installed); otherwise MediaPipe Pose (``mediapipe==0.10.21``,
``model_complexity=1``, its bundled model, offline) on the colour stream, lifted to 3D with the
registered depth, bones longer than a person's dropped; otherwise the take is refused.

A live take tracks asynchronously (:class:`AsyncTracker`): depth frames keep the camera's rate,
the tracker takes the newest frame whenever it is free, and the frames in between get skeletons
interpolated between the tracked frames around them, every joint marked inferred (joint_conf 1;
a tracked frame's visible joints are 2).
"""

from __future__ import annotations

import queue
import threading
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from .frames import DeviceInfo, Frame
from .intrinsics import Intrinsics, deproject
from .joints import KINECT_V1_NAMES, V1_BONES_MAX_M, mediapipe_to_v1


class NoSkeletonSource(RuntimeError):
    """A take cannot be recorded: no skeleton tracker for this source."""


REFUSAL = ("{what} has no skeleton stream and no skeleton tracker is available, so a take would "
           "hold no motion. Install one of: NiTE2 (libNiTE2.so from the NiTE 2.2 redist; set "
           "NITE2_REDIST64 to its folder) for depth-only cameras, or mediapipe==0.10.21 (in the "
           "agent's own environment, since it needs numpy<2: 'make agent' builds capture-agent/.venv; run "
           "capture-agent/.venv/bin/kinegraph-capture) together with a camera that has a colour "
           "stream registered to depth (a Kinect v1: --source freenect).")


def mediapipe_available() -> bool:
    """Whether MediaPipe's pose solution can be imported."""
    try:
        import mediapipe  # noqa: F401
        from mediapipe.python.solutions import pose  # noqa: F401
    except Exception:
        return False
    return True


class MediaPipeLifter:
    """MediaPipe Pose on the colour image, each landmark lifted to 3D with the registered depth.

    A joint's depth is the median of the valid depths in a small window around its pixel (the
    body's surface, as seen by the sensor). Joints MediaPipe has no landmark for are absent.
    """

    joint_set = "kinect_v1"

    def __init__(self, intrinsics: Intrinsics, window_px: int = 2, min_visibility: float = 0.5,
                 static_image_mode: bool = False) -> None:
        from mediapipe.python.solutions import pose as mp_pose
        self.k = intrinsics
        self.window = window_px
        self.min_visibility = min_visibility
        self.seconds: deque[float] = deque(maxlen=600)   # MediaPipe's time of the last calls
        self.dropped_joints = 0                          # lifted joints refused as implausible
        self._pose = mp_pose.Pose(static_image_mode=static_image_mode, model_complexity=1, smooth_landmarks=True,
                                  enable_segmentation=False, min_detection_confidence=0.5,
                                  min_tracking_confidence=0.5)

    def landmarks(self, color: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """MediaPipe's 33 landmarks in pixels (33, 2) and their visibility (33,), or None (nobody)."""
        t0 = time.perf_counter()
        res = self._pose.process(np.ascontiguousarray(color))
        self.seconds.append(time.perf_counter() - t0)
        if res.pose_landmarks is None:
            return None
        h, w = color.shape[:2]
        lm = np.array([(p.x * w, p.y * h) for p in res.pose_landmarks.landmark])
        vis = np.array([p.visibility for p in res.pose_landmarks.landmark])
        return lm, vis

    def __call__(self, frame: Frame) -> tuple[np.ndarray, np.ndarray]:
        """Joints (20, 3) float32 and confidences (20,) uint8 of one frame."""
        j = np.zeros((len(KINECT_V1_NAMES), 3), np.float32)
        c = np.zeros(len(KINECT_V1_NAMES), np.uint8)
        if frame.color is None:
            return j, c
        found = self.landmarks(frame.color)
        if found is None:
            return j, c
        uv, jv = mediapipe_to_v1(*found)
        return self.lift(uv, jv, frame.depth_mm)

    def lift(self, uv: np.ndarray, vis: np.ndarray, depth_mm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        j, c = lift_joints(uv, vis, depth_mm, self.k, self.window, self.min_visibility)
        self.dropped_joints += drop_implausible(j, c)
        return j, c

    def close(self) -> None:
        self._pose.close()


def lift_joints(uv: np.ndarray, vis: np.ndarray, depth_mm: np.ndarray, k: Intrinsics, window_px: int = 2,
                min_visibility: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """Lift pixel joints to 3D with the registered depth.

    Parameters
    ----------
    uv : ndarray of shape (J, 2)
        Pixel positions (u, v).
    vis : ndarray of shape (J,)
        Visibility in [0, 1]; 0 marks an absent joint.
    depth_mm : ndarray of shape (H, W), uint16
    k : Intrinsics
    window_px : int
        Half-size of the window whose median valid depth is the joint's depth.
    min_visibility : float
        At or above: tracked (2); below: inferred (1).

    Returns
    -------
    joints : ndarray of shape (J, 3), float32
        Zero rows where absent or without depth.
    conf : ndarray of shape (J,), uint8
    """
    h, w = depth_mm.shape
    j = np.zeros((len(uv), 3), np.float32)
    c = np.zeros(len(uv), np.uint8)
    r = window_px
    for i, ((u, v), s) in enumerate(zip(uv, vis)):
        if s <= 0:
            continue
        ui, vi = int(round(u)), int(round(v))
        if not (0 <= ui < w and 0 <= vi < h):
            continue
        win = depth_mm[max(vi - r, 0):vi + r + 1, max(ui - r, 0):ui + r + 1]
        win = win[win > 0]
        if win.size == 0:
            continue
        z = float(np.median(win)) / 1000.0
        j[i] = deproject(np.array([u]), np.array([v]), np.array([z]), k)[0]
        c[i] = 2 if s >= min_visibility else 1
    return j, c


def drop_implausible(joints: np.ndarray, conf: np.ndarray,
                     bones: tuple[tuple[int, int, float], ...] = V1_BONES_MAX_M) -> int:
    """Drop (in place) joints whose bone from a kept parent is longer than a person's.

    A landmark at the silhouette's edge can take its depth from the wall behind: its bone is then
    metres long. Bones are checked from the hips outwards, so a dropped elbow leaves its wrist
    unchecked (kept) rather than judged against a missing parent.

    Returns
    -------
    int
        How many joints were dropped (conf set to 0, position to 0).
    """
    dropped = 0
    for a, b, longest in bones:
        if conf[a] > 0 and conf[b] > 0 and float(np.linalg.norm(joints[b] - joints[a])) > longest:
            conf[b] = 0
            joints[b] = 0
            dropped += 1
    return dropped


def interpolate_skeleton(ja: np.ndarray, ca: np.ndarray, jb: np.ndarray, cb: np.ndarray,
                         w: float) -> tuple[np.ndarray, np.ndarray]:
    """Joints a fraction ``w`` of the way from tracked skeleton a to b; joint_conf 1 (inferred)
    where both have the joint, else absent (0)."""
    both = (ca > 0) & (cb > 0)
    j = np.where(both[:, None], (1.0 - w) * ja + w * jb, 0.0).astype(np.float32)
    return j, np.where(both, 1, 0).astype(np.uint8)


class SkeletonInterpolator:
    """Orders frames and their skeletons when only some frames are tracked.

    ``add`` each frame in camera order, saying whether it went to the tracker; ``tracked`` gives a
    tracked frame's skeleton (in any order); ``pop_ready`` returns, in order, every frame whose
    skeleton is now known: a tracked frame's own, or, between two tracked frames at most
    ``max_gap_s`` apart, the interpolation (conf 1), else none (conf 0). ``flush`` (end of take)
    returns the rest: frames after the last tracked one have no skeleton.
    """

    def __init__(self, n_joints: int, max_gap_s: float = 0.5) -> None:
        self.n = n_joints
        self.max_gap_us = int(max_gap_s * 1e6)
        self._pending: deque = deque()     # (key, t_us, item, submitted)
        self._results: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._anchor: tuple[int, np.ndarray, np.ndarray] | None = None
        self.counts = {"tracked": 0, "interpolated": 0, "none": 0}

    def add(self, key: int, t_us: int, item, submitted: bool) -> None:
        """A frame (``key`` unique, ``t_us`` its time) in camera order."""
        self._pending.append((key, int(t_us), item, bool(submitted)))

    def tracked(self, key: int, joints: np.ndarray, conf: np.ndarray) -> None:
        self._results[key] = (joints, conf)

    def _none(self):
        return np.zeros((self.n, 3), np.float32), np.zeros(self.n, np.uint8)

    def _emit_between(self, out: list, upto: int, b: tuple[int, np.ndarray, np.ndarray] | None) -> None:
        for _ in range(upto):
            _key, t, item, _sub = self._pending.popleft()
            a = self._anchor
            if a is not None and b is not None and b[0] - a[0] <= self.max_gap_us and b[2].any() and a[2].any():
                w = (t - a[0]) / max(b[0] - a[0], 1)
                j, c = interpolate_skeleton(a[1], a[2], b[1], b[2], min(max(w, 0.0), 1.0))
            else:
                j, c = self._none()
            self.counts["interpolated" if c.any() else "none"] += 1
            out.append((item, j, c))

    def pop_ready(self) -> list:
        out: list = []
        while True:
            k = next((i for i, e in enumerate(self._pending) if e[3]), None)
            if k is None:
                return out
            key, t = self._pending[k][0], self._pending[k][1]
            if key not in self._results:
                return out
            j, c = self._results.pop(key)
            self._emit_between(out, k, (t, j, c))
            _key, _t, item, _sub = self._pending.popleft()
            self._anchor = (t, j, c)
            self.counts["tracked" if c.any() else "none"] += 1
            out.append((item, j, c))

    def flush(self) -> list:
        out = self.pop_ready()
        while self._pending:   # after the last tracked frame, or sent to a tracker that never answered
            key, _t, item, _sub = self._pending.popleft()
            self._results.pop(key, None)
            j, c = self._none()
            self.counts["none"] += 1
            out.append((item, j, c))
        return out


@dataclass
class TrackStats:
    """What the tracker did during a take."""

    tracked: int = 0          # frames MediaPipe ran on and found a person in
    interpolated: int = 0     # frames given an interpolated skeleton
    without: int = 0          # frames without a skeleton
    seconds: list = field(default_factory=list)   # MediaPipe's time per tracked frame

    def as_dict(self, duration_s: float | None = None) -> dict:
        d = {"tracker": "mediapipe", "tracked": self.tracked, "interpolated": self.interpolated,
             "without_skeleton": self.without}
        if self.seconds:
            d["mediapipe_ms_median"] = round(1000 * float(np.median(self.seconds)), 1)
        if duration_s:
            d["tracked_fps"] = round(self.tracked / duration_s, 2)
        return d


class AsyncTracker:
    """Runs a lifter in its own thread on the newest frame whenever it is free.

    ``push(frame, item)`` from the processing thread returns the frames (``(item, joints, conf)``)
    whose skeletons are known, in camera order; ``finish()`` waits for the frame being tracked and
    returns the rest.
    """

    def __init__(self, lifter, n_joints: int, max_gap_s: float = 0.5) -> None:
        self.lifter = lifter
        self.interp = SkeletonInterpolator(n_joints, max_gap_s)
        self.stats = TrackStats()
        self._jobs: queue.Queue = queue.Queue(maxsize=1)
        self._done: queue.Queue = queue.Queue()
        self._busy = 0
        self._key = 0
        self._thread = threading.Thread(target=self._loop, name="tracker", daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        while True:
            job = self._jobs.get()
            if job is None:
                return
            key, f = job
            t0 = time.perf_counter()
            try:
                j, c = self.lifter(f)
            except Exception as exc:   # handed to the processing thread, which ends the take
                self._done.put((key, exc, None, 0.0))
                continue
            self._done.put((key, j, c, time.perf_counter() - t0))

    def _collect(self, block: bool = False) -> None:
        while self._busy:
            try:
                t, j, c, secs = self._done.get(timeout=60.0) if block else self._done.get_nowait()
            except queue.Empty:
                if block:
                    raise RuntimeError("the skeleton tracker gave no answer within 60 s")
                return
            self._busy -= 1
            if isinstance(j, Exception):
                raise RuntimeError(f"skeleton tracking failed: {j}") from j
            self.stats.seconds.append(secs)
            self.interp.tracked(t, j, c)

    def _count(self, ready: list) -> list:
        c = self.interp.counts
        self.stats.tracked, self.stats.interpolated, self.stats.without = c["tracked"], c["interpolated"], c["none"]
        return ready

    def push(self, frame: Frame, item) -> list:
        self._collect()
        submitted = False
        self._key += 1
        if self._busy == 0:
            self._jobs.put((self._key, frame))
            self._busy += 1
            submitted = True
        self.interp.add(self._key, frame.timestamp_us, item, submitted)
        self._collect()
        return self._count(self.interp.pop_ready())

    def finish(self) -> list:
        self._collect(block=True)
        return self._count(self.interp.flush())

    def close(self) -> None:
        self._jobs.put(None)
        self._thread.join(timeout=10.0)


def skeleton_provider(info: DeviceInfo, *, allow_mediapipe: bool = True):
    """Decide where the take's skeletons come from.

    Returns
    -------
    (joint_set, lifter)
        ``lifter`` is None when the source carries its skeleton, else a callable
        ``lifter(frame) -> (joints, conf)``.

    Raises
    ------
    NoSkeletonSource
        With what to install.
    """
    if info.joint_set is not None:
        return info.joint_set, None
    if info.has_color and allow_mediapipe and mediapipe_available():
        return MediaPipeLifter.joint_set, MediaPipeLifter(info.intrinsics)
    what = f"{info.name} ({info.kind}: {info.uri})"
    if info.has_color and not mediapipe_available():
        what += ", which has colour but MediaPipe is not installed,"
    raise NoSkeletonSource(REFUSAL.format(what=what))
