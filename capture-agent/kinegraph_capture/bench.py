"""``kinegraph-capture bench``: capture-to-server throughput of 640x480 depth-derived clouds.

A camera delivering pre-rendered 640x480 synthetic frames at 30 fps feeds the real recorder
(segmentation, deprojection, chunks fsynced into a spool) with the live uploader sending to a
kinegraph server on loopback. Figures: frames per second that reached the server over the
take against the 30 fps target (``fps``: frames stored per second between the first and the
last stored chunk; ``end_to_end_fps``: all frames over the whole run, including the last
chunk's latency), frames dropped by the agent, the agent's own rate into the spool, points per
frame, megabytes per second, and how long after the end of the take the last chunk was stored.

``run_tracking_bench``: the skeleton rate MediaPipe keeps beside the depth rate (the ``tracking:``
line of ``kinegraph-capture bench``).
"""

from __future__ import annotations

import tempfile
import threading
import time
from pathlib import Path

import httpx
import numpy as np

from .recorder import Recorder, RecordParams
from .sources.synthetic import LoopSource, SyntheticParams, SyntheticSource
from .spool import Spool
from .uploader import Uploader, UploadParams

TARGET_FPS = 30.0


def format_line(name: str, figures: dict) -> str:
    parts = []
    for k, v in figures.items():
        parts.append(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}")
    return f"{name}: " + " ".join(parts)


def _measure(server: str, token: str, seconds: float, spool_dir: Path) -> dict:
    synth = SyntheticSource(None, SyntheticParams(width=640, height=480, fps=TARGET_FPS))
    synth.open()
    rendered = [synth.read() for _ in range(int(TARGET_FPS * synth.p.period_s))]   # one arm lift
    # Warm-up take (not measured): a kiosk's server has long been running.
    warm = LoopSource(rendered, synth.info, 1.0)
    warm.open()
    wrec = Recorder(warm, Spool(spool_dir), "warm-up", RecordParams())
    wrec.run()
    wup = Uploader(server, token, UploadParams())
    wup.upload(wrec.take)
    wup.close()
    src = LoopSource(rendered, synth.info, seconds)
    src.open()
    stop = threading.Event()
    rec = Recorder(src, Spool(spool_dir), "bench", RecordParams(), stop=stop)
    stored: list[tuple[float, int]] = []   # (time, frames on the server) after each chunk
    frames_per_seq = {}

    def progress(take, sent, total, sent_bytes):
        if not frames_per_seq or len(frames_per_seq) < total:
            frames_per_seq.update({e.seq: e.frames for e in take.entries()})
        stored.append((time.monotonic(), sum(frames_per_seq.get(i, 0) for i in range(sent))))
    up = Uploader(server, token, UploadParams(), progress=progress)
    result: dict = {}
    t = threading.Thread(target=lambda: result.setdefault("motion", up.upload(rec.take, follow=True)), daemon=True)
    t0 = time.monotonic()
    t.start()
    stats = rec.run()
    t_rec = time.monotonic()
    t.join()
    t_up = time.monotonic()
    m = rec.take.manifest
    r = httpx.get(f"{server}/api/v1/captures/{m['capture_id']}", headers={"Authorization": f"Bearer {token}"}, timeout=30)
    r.raise_for_status()
    arrived = int(r.json()["frames"])
    size = sum(e.bytes for e in rec.take.entries())
    wall = t_up - t0
    # Sustained rate: frames stored between the first and the last stored chunk, per second.
    if len(stored) >= 2:
        fps = (stored[-1][1] - stored[0][1]) / max(stored[-1][0] - stored[0][0], 1e-9)
    else:
        fps = arrived / max(wall, 1e-9)
    up.close()
    return {
        "fps": fps, "target_fps": int(TARGET_FPS), "dropped": stats.frames_dropped,
        "end_to_end_fps": arrived / max(wall, 1e-9),
        "offered": src.offered, "arrived": arrived, "seconds": round(wall, 2),
        "spool_fps": stats.frames_processed / max(t_rec - t0, 1e-9),
        "points_per_frame": int(stats.points / max(stats.frames_processed, 1)),
        "mb_per_s": size / 1e6 / max(wall, 1e-9), "upload_lag_s": round(t_up - t_rec, 2),
        "retries": up.retries, "chunks": m["last_seq"] + 1,
        "put_ms_median": round(1000 * float(np.median(up.put_seconds)), 1) if up.put_seconds else 0.0,
        "chunk_mb": round(size / 1e6 / max(m["last_seq"] + 1, 1), 2),
    }


def run_tracking_bench(seconds: float, photo: str | None = None) -> dict:
    """Skeleton rate beside depth rate: a 30 fps RGB-D camera showing a real person (the installed
    photograph, :mod:`kinegraph_capture.photo`) feeds the recorder with MediaPipe tracking
    asynchronously, as in a live take. Figures: depth frames into the spool per second
    (``depth_fps``), frames MediaPipe tracked per second (``tracked_fps``), how many were
    interpolated, MediaPipe's median time per tracked frame, frames dropped.

    Returns ``{"mediapipe": "unavailable", "why": ...}`` when MediaPipe or the photograph is missing.
    """
    from .frames import DeviceInfo, Frame
    from .photo import PhotoScene, find_photo
    from .sources.freenect import FreenectCalibration
    from .trackers import mediapipe_available
    if not mediapipe_available():
        return {"mediapipe": "unavailable", "why": "not installed here (the agent's own environment: make agent)"}
    if photo is None and find_photo() is None:
        return {"mediapipe": "unavailable", "why": "no photograph of a person (make agent installs one, or --photo)"}
    k = FreenectCalibration().rgb_intrinsics()
    scene = PhotoScene(k, photo=photo)
    n = 2 * scene.p.swing_frames
    frames = []
    for i in range(n):
        d, c, _ = scene.frame(i)
        frames.append(Frame(i, 0, d, color=c))
    info = DeviceInfo(kind="photo", uri="photo", name="photographed person", vendor="kinegraph", sensor="kinect_v1",
                      fps=TARGET_FPS, intrinsics=k, has_color=True, joint_set=None)
    src = LoopSource(frames, info, seconds)
    src.open()
    with tempfile.TemporaryDirectory(prefix="kg-track-bench-") as tmp:
        rec = Recorder(src, Spool(tmp), "tracking bench", RecordParams(track_async=True))
        stats = rec.run()
    t = stats.tracking
    span = max((stats.last_frame or time.monotonic()) - (stats.first_frame or stats.started), 1e-6)
    span *= stats.frames_read / max(stats.frames_read - 1, 1)
    return {"depth_fps": stats.frames_processed / span, "tracked_fps": t.tracked / span, "target_fps": int(TARGET_FPS),
            "tracked": t.tracked, "interpolated": t.interpolated, "without_skeleton": t.without,
            "mediapipe_ms": round(1000 * float(np.median(t.seconds)), 1) if t.seconds else 0.0,
            "dropped": stats.frames_dropped, "frames": stats.frames_processed}


def run_bench(quick: bool = False, seconds: float | None = None, server: str | None = None,
              token: str | None = None) -> dict:
    """Run the throughput measurement; starts a loopback server unless ``server`` is given."""
    seconds = seconds or (4.0 if quick else 20.0)
    with tempfile.TemporaryDirectory(prefix="kg-capture-bench-") as tmp:
        tmp = Path(tmp)
        if server:
            if not token:
                raise ValueError("--server needs --token (an agent token of that server)")
            return _measure(server, token, seconds, tmp / "spool")
        from .localserver import LocalServer
        with LocalServer(tmp / "data") as srv:
            return _measure(srv.url, srv.agent_token("bench"), seconds, tmp / "spool")


def run(quick: bool = False) -> dict:
    """Entry point shaped like the backend's benchmark modules (``run(quick) -> figures``)."""
    return run_bench(quick=quick)
