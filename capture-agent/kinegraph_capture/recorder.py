"""Record a take: source -> skeleton -> person cloud -> chunks in the spool (-> live upload).

Three threads: the camera reader (never blocked by processing: when the queue is full a frame
is dropped and counted), the processor (skeleton, segmentation, cloud), and the chunk writer
(encode, fsync into the spool). A killed recorder loses only the frames not yet in a chunk.
"""

from __future__ import annotations

import queue
import threading
import time
from dataclasses import dataclass, field, replace

import numpy as np

from .chunks import ProcessedFrame, encode_chunk
from .cloud import mask_to_cloud, voxel_downsample
from .frames import DeviceInfo, Frame
from .joints import joint_names
from .segment import SegmentParams, Segmenter
from .sources.base import EndOfStream, Source, SourceError, offer
from .spool import Spool, Take
from .trackers import AsyncTracker, TrackStats, skeleton_provider


@dataclass(frozen=True)
class RecordParams:
    """Knobs of a recording."""

    chunk_frames: int = 30        # frames per chunk (1 s at 30 fps): the most a kill -9 can lose
    voxel_m: float = 0.0          # voxel size of the clouds in metres (0: every person pixel)
    queue_frames: int = 30        # frames buffered between camera and processing before dropping (1 s)
    lossless: bool = False        # wait for processing instead of dropping (replaying recordings)
    read_timeout_s: float = 0.5   # longest wait for one frame
    max_silence_s: float = 5.0    # a camera silent for this long ends the take with an error
    colors: bool = True           # keep registered colours per point when the source has them
    # Skeletons from a tracker (MediaPipe): True tracks in its own thread at the rate it can keep
    # and interpolates the frames between (a live take); False tracks every frame in line (a
    # replay); None: asynchronous unless lossless.
    track_async: bool | None = None
    max_interpolation_s: float = 0.5   # longest gap between tracked frames that is interpolated

    def __post_init__(self) -> None:
        if self.chunk_frames < 1:
            raise ValueError(f"chunk_frames must be >= 1, got {self.chunk_frames}")
        if self.queue_frames < 1:
            raise ValueError(f"queue_frames must be >= 1, got {self.queue_frames}")


@dataclass
class RecordStats:
    """What happened during a take (filled while recording)."""

    frames_read: int = 0
    frames_processed: int = 0
    frames_dropped: int = 0       # dropped by the agent (queue full) or by the device (index gaps)
    frames_with_skeleton: int = 0
    chunks: int = 0
    points: int = 0
    tracking: TrackStats | None = None   # when a tracker (MediaPipe) made the skeletons
    started: float = field(default_factory=time.monotonic)
    first_frame: float | None = None
    last_frame: float | None = None
    last_chunk: float | None = None
    error: str | None = None


class FrameProcessor:
    """Skeleton and person cloud of one frame."""

    def __init__(self, info: DeviceInfo, joint_set: str, lifter, segment: SegmentParams = SegmentParams(),
                 background_m: np.ndarray | None = None, voxel_m: float = 0.0, colors: bool = True) -> None:
        self.k = info.intrinsics
        self.n_joints = len(joint_names(joint_set))
        self.lifter = lifter
        self.segmenter = Segmenter(self.k, segment, background_m)
        self.voxel_m = voxel_m
        self.colors = colors

    def __call__(self, f: Frame) -> ProcessedFrame:
        return self.cloud(f, *self.skeleton(f))

    def skeleton(self, f: Frame) -> tuple[np.ndarray, np.ndarray]:
        """The frame's own skeleton, else the lifter's, else none."""
        if f.joints is not None:
            return np.asarray(f.joints, np.float32), np.asarray(f.joint_conf, np.uint8)
        if self.lifter is not None:
            return self.lifter(f)
        return np.zeros((self.n_joints, 3), np.float32), np.zeros(self.n_joints, np.uint8)

    def cloud(self, f: Frame, joints: np.ndarray, conf: np.ndarray) -> ProcessedFrame:
        """The person's cloud of a frame, with the given skeleton."""
        if joints.shape != (self.n_joints, 3):
            raise SourceError(f"skeleton has shape {joints.shape}, expected ({self.n_joints}, 3)")
        joints = np.where(conf[:, None] > 0, np.nan_to_num(joints, nan=0.0, posinf=0.0, neginf=0.0), 0).astype(np.float32)
        mask = self.segmenter.mask(f.depth_mm, f.user_map, f.user_id)
        pts, cols = mask_to_cloud(f.depth_mm, mask, self.k, f.color if self.colors else None)
        if self.voxel_m > 0:
            pts, cols = voxel_downsample(pts, cols, self.voxel_m)
        return ProcessedFrame(timestamp_us=int(f.timestamp_us), joints=joints, joint_conf=conf,
                              valid=bool(conf.any()), points=pts, colors=cols)


class Recorder:
    """Records one take from an open source into the spool.

    Parameters
    ----------
    source : Source
        Opened by the caller (``info`` is read from it).
    spool : Spool
    name : str
        The take's name ("arm raise").
    params : RecordParams
    segment : SegmentParams
    background_m : ndarray of shape (H, W), optional
        Background model (empty scene) for the segmentation.
    stop : threading.Event, optional
        Set it to end the take (keyboard, kiosk command, --seconds).

    Raises
    ------
    NoSkeletonSource
        Before anything is spooled, when no skeleton can be had for this source.
    """

    def __init__(self, source: Source, spool: Spool, name: str, params: RecordParams = RecordParams(),
                 segment: SegmentParams = SegmentParams(), background_m: np.ndarray | None = None,
                 stop: threading.Event | None = None) -> None:
        self.source = source
        self.info = source.info
        self.params = params
        self.joint_set, lifter = skeleton_provider(self.info)
        self.tracker: AsyncTracker | None = None
        if lifter is not None and (params.track_async or (params.track_async is None and not params.lossless)):
            self.tracker = AsyncTracker(lifter, len(joint_names(self.joint_set)), params.max_interpolation_s)
        self.lifter = lifter
        self.processor = FrameProcessor(self.info, self.joint_set, None if self.tracker else lifter, segment,
                                        background_m, params.voxel_m, params.colors)
        self.stop = stop or threading.Event()
        self.stats = RecordStats()
        self.take: Take = spool.create(
            name, fps=self.info.fps, joint_set=self.joint_set, sensor=self.info.sensor,
            intrinsics=self.info.intrinsics.to_dict(),
            source={"kind": self.info.kind, "uri": self.info.uri, "name": self.info.name, "vendor": self.info.vendor})
        self._frames: queue.Queue = queue.Queue(maxsize=params.queue_frames)
        self._chunks: queue.Queue = queue.Queue(maxsize=1)   # at most one encoded chunk waits for the disk
        self.latest: ProcessedFrame | None = None   # for previews

    # -- threads ---------------------------------------------------------------------------
    def _read_loop(self) -> None:
        last_index = None
        silent_since = time.monotonic()
        try:
            while not self.stop.is_set():
                try:
                    f = self.source.read(self.params.read_timeout_s)
                except EndOfStream:
                    break
                if f is None:
                    if time.monotonic() - silent_since > self.params.max_silence_s:
                        raise SourceError(f"no frame from {self.info.name} for {self.params.max_silence_s:g} s; "
                                          "is the camera plugged in and not used by another program?")
                    continue
                silent_since = time.monotonic()
                self.stats.last_frame = silent_since
                if self.stats.first_frame is None:
                    self.stats.first_frame = silent_since
                self.stats.frames_read += 1
                if last_index is not None and f.index > last_index + 1:
                    self.stats.frames_dropped += f.index - last_index - 1   # the device skipped them
                last_index = f.index
                if offer(self._frames, f, self.stop, self.params.lossless):
                    self.stats.frames_dropped += 1
        except Exception as exc:
            self.stats.error = str(exc)
        finally:
            self._frames.put(None)

    def _process_loop(self) -> None:
        buf: list[ProcessedFrame] = []
        last_ts = -1

        def emit(pf: ProcessedFrame) -> None:
            nonlocal buf, last_ts
            if pf.timestamp_us < last_ts:   # the wire format wants non-decreasing time
                pf = ProcessedFrame(last_ts, pf.joints, pf.joint_conf, pf.valid, pf.points, pf.colors)
            last_ts = pf.timestamp_us
            self.latest = pf
            self.stats.frames_processed += 1
            self.stats.frames_with_skeleton += int(pf.valid)
            self.stats.points += len(pf.points)
            buf.append(pf)
            if len(buf) >= self.params.chunk_frames:
                self._chunks.put(buf)
                buf = []

        def with_skeleton(ready: list) -> None:
            for pf, joints, conf in ready:
                emit(replace(pf, joints=joints, joint_conf=conf, valid=bool(conf.any())))

        try:
            while True:
                f = self._frames.get()
                if f is None:
                    break
                if self.tracker is not None:
                    n = self.processor.n_joints
                    pf = self.processor.cloud(f, np.zeros((n, 3), np.float32), np.zeros(n, np.uint8))
                    with_skeleton(self.tracker.push(f, pf))
                else:
                    emit(self.processor(f))
            if self.tracker is not None:
                with_skeleton(self.tracker.finish())
        except Exception as exc:
            self.stats.error = self.stats.error or f"processing failed: {exc}"
            self.stop.set()
            while self._frames.get() is not None:   # let the reader finish
                pass
        finally:
            if buf:
                self._chunks.put(buf)
            self._chunks.put(None)

    def _write_loop(self) -> None:
        try:
            while True:
                frames = self._chunks.get()
                if frames is None:
                    break
                data = encode_chunk(frames)
                self.take.append_chunk(data, len(frames))
                self.stats.chunks += 1
                self.stats.last_chunk = time.monotonic()
        except Exception as exc:
            self.stats.error = self.stats.error or f"spooling failed: {exc}"
            self.stop.set()
            while self._chunks.get() is not None:
                pass

    # -- running ---------------------------------------------------------------------------
    def run(self) -> RecordStats:
        """Record until the source ends or ``stop`` is set; the take is then finished."""
        threads = [threading.Thread(target=t, name=n, daemon=True) for t, n in
                   ((self._read_loop, "camera"), (self._process_loop, "process"), (self._write_loop, "spool"))]
        try:
            for t in threads:
                t.start()
            for t in threads:
                while t.is_alive():
                    t.join(timeout=0.2)
        except KeyboardInterrupt:
            self.stop.set()
            for t in threads:
                t.join()
        finally:
            extra = {}
            if self.tracker is not None:
                self.tracker.close()
                self.stats.tracking = self.tracker.stats
            elif self.lifter is not None and getattr(self.lifter, "seconds", None):
                self.stats.tracking = TrackStats(tracked=self.stats.frames_with_skeleton,
                                                 without=self.stats.frames_processed - self.stats.frames_with_skeleton,
                                                 seconds=list(self.lifter.seconds))
            if self.stats.tracking is not None:
                first = self.stats.first_frame or self.stats.started
                last = self.stats.last_frame or time.monotonic()
                # tracked frames per second of the take (its first to its last camera frame)
                n = max(self.stats.frames_read, 1)
                extra["skeletons"] = self.stats.tracking.as_dict(max((last - first) * n / max(n - 1, 1), 1e-6))
            if self.lifter is not None and hasattr(self.lifter, "close"):
                self.lifter.close()
            self.take.finish(dropped_frames=self.stats.frames_dropped, error=self.stats.error,
                             frames_with_skeleton=self.stats.frames_with_skeleton, **extra)
            self.take.unlock()
        return self.stats


def replay_all(source: Source, spool: Spool, name: str, params: RecordParams | None = None, **kw) -> tuple[Take, RecordStats]:
    """Replay a recording into a take without dropping frames."""
    params = params or RecordParams(lossless=True)
    rec = Recorder(source, spool, name, params, **kw)
    stats = rec.run()
    return rec.take, stats
