"""``kinegraph-capture``: record takes at the kiosk and upload them.

Commands: ``devices``, ``record``, ``replay``, ``upload``, ``reupload``, ``status``, ``kiosk``,
``bench``.
The server and token come from ``--server`` / ``--token`` or ``KINEGRAPH_SERVER`` /
``KINEGRAPH_AGENT_TOKEN``; the spool from ``--spool`` or ``KINEGRAPH_SPOOL``
(default ``~/.kinegraph-capture/spool``).
"""

from __future__ import annotations

import argparse
import os
import select
import signal
import socket
import sys
import threading
import time
from pathlib import Path

from .recorder import Recorder, RecordParams
from .segment import SegmentParams, background_from_frames
from .sources import EndOfStream, SourceError, open_source
from .spool import Spool, TakeLocked
from .trackers import NoSkeletonSource, mediapipe_available
from .uploader import UploadGaveUp, Uploader, UploadParams, UploadRefused, terminal_progress


class CLIError(Exception):
    """A user error, printed as ``kinegraph-capture: error: ...`` (exit status 2)."""


def _spool(args) -> Spool:
    return Spool(args.spool or os.environ.get("KINEGRAPH_SPOOL") or Path.home() / ".kinegraph-capture" / "spool")


def _uploader(args, stop: threading.Event | None = None, quiet: bool = False) -> Uploader | None:
    server = args.server or os.environ.get("KINEGRAPH_SERVER")
    token = args.token or os.environ.get("KINEGRAPH_AGENT_TOKEN")
    if not server:
        return None
    if not token:
        raise CLIError("uploading needs an agent token: --token or KINEGRAPH_AGENT_TOKEN "
                       "(create one in the editor or with POST /api/v1/tokens {\"kind\": \"agent\"})")
    params = UploadParams(give_up_s=args.give_up, backoff_max_s=args.backoff_max)
    return Uploader(server, token, params, progress=None if quiet else terminal_progress, stop=stop)


def _common(p: argparse.ArgumentParser, upload: bool = True) -> None:
    p.add_argument("--spool", help="spool folder (default $KINEGRAPH_SPOOL or ~/.kinegraph-capture/spool)")
    if upload:
        p.add_argument("--server", help="server URL, e.g. http://192.168.1.10:8000 (default $KINEGRAPH_SERVER)")
        p.add_argument("--token", help="agent token (default $KINEGRAPH_AGENT_TOKEN)")
        p.add_argument("--give-up", type=float, default=None, metavar="S",
                       help="stop retrying an unreachable server after S seconds (default: keep trying)")
        p.add_argument("--backoff-max", type=float, default=UploadParams.backoff_max_s, metavar="S",
                       help="longest wait between retries (exponential backoff from 0.25 s)")


def _record_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--name", required=True, help="name of the take, e.g. 'arm raise'")
    p.add_argument("--chunk-frames", type=int, default=RecordParams.chunk_frames, help="frames per chunk")
    p.add_argument("--voxel", type=float, default=0.0, metavar="M", help="voxel downsampling of clouds in metres (0: off)")
    p.add_argument("--no-upload", action="store_true", help="only spool; upload later with 'upload'")
    p.add_argument("--far", type=float, default=SegmentParams.far_m, metavar="M", help="ignore depth beyond M metres")
    _common(p)


# -- devices ---------------------------------------------------------------------------------
def cmd_devices(args) -> int:
    from .sources.openni import list_devices, nite_available, OpenNI2Source
    print("OpenNI2 devices:")
    try:
        uris = list_devices()
    except SourceError as exc:
        print(f"  (OpenNI2 unavailable: {exc})")
        uris = []
    if not uris:
        print("  none plugged in (Kinect v1: libfreenect's OpenNI2 driver; Kinect v2: libfreenect2's; see README)")
    for uri in uris:
        try:
            with OpenNI2Source(uri) as src:
                i = src.info
                print(f"  openni:{uri}  {i.vendor} {i.name}  {i.extra['mode']}  colour={'yes' if i.has_color else 'no'}"
                      f"  fx={i.intrinsics.fx:.1f}")
        except SourceError as exc:
            print(f"  openni:{uri}  (cannot open: {exc})")
    print("Kinect v1 through libfreenect (no OpenNI2 driver needed):")
    try:
        from .sources.freenect import count_devices
        n = count_devices()
        for i in range(n):
            print(f"  freenect:{i}  Kinect v1 (Xbox 360), 640x480 depth registered to colour, tilt/accelerometer")
        if not n:
            print("  none plugged in (its own power adapter; Debian's udev rule gives the plugdev group access)")
    except SourceError as exc:
        print(f"  (libfreenect unavailable: {exc})")
    print("other sources:")
    print("  synthetic               a rendered person lifting the arms (carries its skeleton)")
    print("  synthetic:depth-only    the same without skeleton")
    print("  fakenect:<folder>       a libfreenect dump (fakenect-record's INDEX.txt + files) replayed as a Kinect v1")
    print("  <file>.oni              an OpenNI2 recording replayed as a device")
    print("  <file>.npz | <folder>   a recorded depth (+ skeleton, + colour) sequence")
    print("skeleton trackers:")
    print(f"  NiTE2 user tracker: {'available' if nite_available() else 'not installed (libNiTE2.so; set NITE2_REDIST64)'}")
    print(f"  MediaPipe Pose:     {'available' if mediapipe_available() else 'not installed (mediapipe==0.10.21, needs numpy<2)'}")
    if not mediapipe_available():
        print("                      the agent's own environment has it: make agent, then capture-agent/.venv/bin/kinegraph-capture")
    return 0


# -- record / replay ---------------------------------------------------------------------------
_stdin_closed = False


def _wait_key(timeout: float) -> bool:
    """Whether Enter was pressed within ``timeout``; a closed stdin (a service) never presses it."""
    global _stdin_closed
    if _stdin_closed:
        time.sleep(timeout)
        return False
    try:
        r, _, _ = select.select([sys.stdin], [], [], timeout)
    except (ValueError, OSError):
        _stdin_closed = True
        return False
    if r:
        if sys.stdin.readline() == "":   # end of input: stop with SIGTERM / --seconds instead
            _stdin_closed = True
            return False
        return True
    return False


def _capture_background(src, seconds: float) -> "object":
    import numpy as np
    frames = []
    end = time.monotonic() + seconds
    print(f"capturing the empty scene for {seconds:g} s: stay out of view", file=sys.stderr)
    while time.monotonic() < end:
        try:
            f = src.read(0.5)
        except EndOfStream:
            break
        if f is not None:
            frames.append(f.depth_mm)
    if not frames:
        raise CLIError("no frames arrived while capturing the empty scene")
    return background_from_frames(np.stack(frames))


def format_tracking(d: dict) -> str:
    """One line on how a take's skeletons were made (the manifest's ``skeletons``)."""
    rate = f", {d['tracked_fps']:g} per second" if "tracked_fps" in d else ""
    ms = f", {d['mediapipe_ms_median']:g} ms each" if "mediapipe_ms_median" in d else ""
    return (f"skeletons: {d.get('tracked', 0)} frames tracked by MediaPipe{rate}{ms}; {d.get('interpolated', 0)} "
            f"interpolated between tracked frames (joint_conf 1); {d.get('without_skeleton', 0)} without a skeleton")


def _run_take(args, src, lossless: bool) -> int:
    stop = threading.Event()
    background = _capture_background(src, args.empty_scene) if getattr(args, "empty_scene", 0) else None
    uploader = None if args.no_upload else _uploader(args, stop=None)
    if uploader is not None and uploader.check() is None:
        print(f"kinegraph-capture: {uploader.server} is not reachable now; the take is spooled and sent "
              "as soon as it answers", file=sys.stderr)
    params = RecordParams(chunk_frames=args.chunk_frames, voxel_m=args.voxel, lossless=lossless)
    rec = Recorder(src, _spool(args), args.name, params, SegmentParams(far_m=args.far), background, stop)
    take = rec.take
    print(f"take {take.id} ({args.name!r}) -> {take.folder}", file=sys.stderr)
    up_result: dict = {}
    up_thread = None
    if uploader is not None:
        def live():
            try:
                up_result["motion"] = uploader.upload(take, follow=True)
            except (UploadRefused, UploadGaveUp) as exc:
                up_result["error"] = str(exc)
            except KeyboardInterrupt:
                pass
        up_thread = threading.Thread(target=live, name="upload", daemon=True)
        up_thread.start()
    seconds = getattr(args, "seconds", None)
    old = signal.signal(signal.SIGTERM, lambda *a: stop.set())

    def stopper():
        t0 = time.monotonic()
        while not stop.is_set():
            if seconds is not None:
                if time.monotonic() - t0 >= seconds:
                    stop.set()
                stop.wait(0.05)
            elif _wait_key(0.2):
                stop.set()
    if not lossless:
        threading.Thread(target=stopper, daemon=True).start()
        if seconds is None:
            print("recording: press Enter to stop", file=sys.stderr)
    try:
        stats = rec.run()
    finally:
        stop.set()
        signal.signal(signal.SIGTERM, old)
    m = take.manifest
    print(f"\nspooled {m['frames']} frames in {m['last_seq'] + 1} chunks, {stats.frames_dropped} dropped, "
          f"{stats.frames_with_skeleton} with a skeleton, {stats.points / max(stats.frames_processed, 1):.0f} points/frame",
          file=sys.stderr)
    if stats.tracking is not None:
        print(format_tracking(m.get("skeletons", {})), file=sys.stderr)
    if stats.error:
        print(f"kinegraph-capture: the take ended early: {stats.error}", file=sys.stderr)
    if up_thread is not None:
        try:
            while up_thread.is_alive():
                up_thread.join(0.2)
        except KeyboardInterrupt:
            uploader.stop.set()
            print("\nupload interrupted; the take stays in the spool: run 'kinegraph-capture upload'", file=sys.stderr)
            return 130
        if "error" in up_result:
            print(f"kinegraph-capture: upload failed: {up_result['error']}", file=sys.stderr)
            return 1
        print(f"uploaded: motion {up_result.get('motion')}")
    else:
        print(f"take {take.id} is in the spool; upload it with 'kinegraph-capture upload {take.id}'")
    return 1 if stats.error else 0


def cmd_record(args) -> int:
    src = open_source(args.source, seconds=None, realtime=True)
    src.open()
    try:
        if args.countdown > 0 or args.seconds is None:
            if args.seconds is None and sys.stdin.isatty():
                print("press Enter to start", file=sys.stderr)
                while not _wait_key(0.5):
                    pass
            for i in range(int(args.countdown), 0, -1):
                print(f"{i}...", file=sys.stderr, flush=True)
                time.sleep(1)
        return _run_take(args, src, lossless=False)
    finally:
        src.close()


def cmd_replay(args) -> int:
    src = open_source(args.recording, realtime=False)
    src.open()
    try:
        return _run_take(args, src, lossless=True)
    finally:
        src.close()


# -- upload / status -----------------------------------------------------------------------------
def _upload_takes(args, force: bool) -> int:
    spool = _spool(args)
    up = _uploader(args)
    if up is None:
        raise CLIError("no server: pass --server URL or set KINEGRAPH_SERVER")
    takes = [spool.find(k) for k in args.takes] if args.takes else [t for t in spool.takes() if not t.manifest["uploaded"]]
    rc = 0
    for take in takes:
        if take.is_recording():
            print(f"{take.id}: still being recorded, skipped", file=sys.stderr)
            continue
        rep = spool.recover(take)
        if rep is not None:
            print(f"{take.id}: recovered an interrupted take: {rep}", file=sys.stderr)
        try:
            motion = up.upload(take, force=force)
            print(f"{take.id} ({take.name}): motion {motion}")
        except UploadRefused as exc:
            print(f"{take.id}: refused: {exc}", file=sys.stderr)
            rc = 1
        except UploadGaveUp as exc:
            print(f"{take.id}: {exc}", file=sys.stderr)
            return 1
    if not takes:
        print("nothing to upload")
    return rc


def cmd_upload(args) -> int:
    return _upload_takes(args, force=False)


def cmd_reupload(args) -> int:
    if not args.takes:
        raise CLIError("name the take(s) to send again (see 'kinegraph-capture status')")
    return _upload_takes(args, force=True)


def cmd_status(args) -> int:
    takes = _spool(args).takes()
    if not takes:
        print("the spool is empty")
    for t in takes:
        m = t.manifest
        state = "recording" if t.is_recording() else ("finished" if m["finished"] else "interrupted (run upload to recover)")
        if m.get("interrupted"):
            state = "finished (interrupted)"
        up = f"uploaded -> motion {m['motion_id']}" if m["uploaded"] else ("not uploaded" if not m.get("capture_id") else f"partly uploaded (capture {m['capture_id']})")
        bad = t.verify() if args.verify else []
        print(f"{t.id}  {m['name']!r}  {m['frames']} frames  {m['last_seq'] + 1} chunks  dropped={m['dropped_frames']}  "
              f"{state}  {up}{'  DAMAGED chunks ' + str(bad) if bad else ''}")
    return 0


def cmd_kiosk(args) -> int:
    from .kiosk import Kiosk
    server = args.server or os.environ.get("KINEGRAPH_SERVER")
    token = args.token or os.environ.get("KINEGRAPH_AGENT_TOKEN")
    if not server or not token:
        raise CLIError("kiosk mode needs --server and --token (or KINEGRAPH_SERVER / KINEGRAPH_AGENT_TOKEN)")
    src = open_source(args.source, seconds=None, realtime=True)
    src.open()
    stop = threading.Event()
    old = signal.signal(signal.SIGTERM, lambda *a: stop.set())
    try:
        background = _capture_background(src, args.empty_scene) if args.empty_scene else None
        kiosk = Kiosk(src, _spool(args), server, token, args.kiosk_name,
                      RecordParams(chunk_frames=args.chunk_frames, voxel_m=args.voxel), SegmentParams(far_m=args.far),
                      background, stop=stop,
                      upload=UploadParams(give_up_s=None, backoff_max_s=args.backoff_max))
        print(f"kiosk {args.kiosk_name!r}: connected to {server}; start and stop takes from the editor "
              "(Ctrl-C or SIGTERM to quit)", file=sys.stderr, flush=True)
        kiosk.run()
    except KeyboardInterrupt:
        stop.set()
    finally:
        signal.signal(signal.SIGTERM, old)
        src.close()
    return 0


def cmd_bench(args) -> int:
    from .bench import format_line, run_bench, run_tracking_bench
    if args.photo is not None and not Path(args.photo).is_file():
        raise CLIError(f"--photo {args.photo}: no such file")
    if not args.tracking_only:
        figures = run_bench(quick=args.quick, seconds=args.seconds, server=args.server, token=args.token)
        print(format_line("capture", figures), flush=True)
    track = run_tracking_bench(args.seconds or (3.0 if args.quick else 10.0), photo=args.photo)
    print(format_line("tracking", track), flush=True)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="kinegraph-capture", description="record takes with a depth camera and upload them to kinegraph")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    p = sub.add_parser("devices", help="list OpenNI2 devices, other sources and skeleton trackers")
    p.set_defaults(func=cmd_devices)
    p = sub.add_parser("record", help="record a take from a camera into the spool (and upload it live)")
    p.add_argument("--source", default="openni", help="openni, openni:<uri>, freenect, freenect:<n>, fakenect:<dump>, "
                   "synthetic, a .oni file or a recording")
    p.add_argument("--seconds", type=float, default=None, help="length of the take (default: until Enter)")
    p.add_argument("--countdown", type=float, default=3, help="seconds of countdown before recording")
    p.add_argument("--empty-scene", type=float, default=0, metavar="S",
                   help="first capture S seconds of the empty scene as the background model")
    _record_args(p)
    p.set_defaults(func=cmd_record)
    p = sub.add_parser("replay", help="replay a recording (.oni, .npz, folder) into a take, every frame")
    p.add_argument("recording", help="path of the recording (.oni, .npz, folder) or fakenect:<dump folder>")
    _record_args(p)
    p.set_defaults(func=cmd_replay)
    for name, func, help_ in (("upload", cmd_upload, "upload spooled takes (default: all not yet uploaded); resumes"),
                              ("reupload", cmd_reupload, "send spooled takes again, every chunk")):
        p = sub.add_parser(name, help=help_)
        p.add_argument("takes", nargs="*", metavar="TAKE", help="take folder names, ids or names")
        _common(p)
        p.set_defaults(func=func)
    p = sub.add_parser("status", help="list the spooled takes")
    p.add_argument("--verify", action="store_true", help="also re-check every chunk's SHA-256")
    _common(p, upload=False)
    p.set_defaults(func=cmd_status)
    p = sub.add_parser("kiosk", help="stay connected: the editor starts and stops named takes (live preview in the editor)")
    p.add_argument("--source", default="openni", help="openni, openni:<uri>, freenect, freenect:<n>, fakenect:<dump>, "
                   "synthetic, a .oni file or a recording")
    p.add_argument("--kiosk-name", default=socket.gethostname(), help="name shown in the editor (default: host name)")
    p.add_argument("--chunk-frames", type=int, default=RecordParams.chunk_frames, help="frames per chunk")
    p.add_argument("--voxel", type=float, default=0.0, metavar="M", help="voxel downsampling of clouds in metres (0: off)")
    p.add_argument("--far", type=float, default=SegmentParams.far_m, metavar="M", help="ignore depth beyond M metres")
    p.add_argument("--empty-scene", type=float, default=0, metavar="S",
                   help="first capture S seconds of the empty scene as the background model")
    _common(p)
    p.set_defaults(func=cmd_kiosk)
    p = sub.add_parser("bench", help="capture-to-server throughput of 640x480 clouds ('capture: fps=...') and the "
                                     "tracked skeleton rate beside the depth rate ('tracking: depth_fps=... tracked_fps=...')")
    p.add_argument("--quick", action="store_true", help="a shorter run")
    p.add_argument("--seconds", type=float, default=None, help="length of the measured run")
    p.add_argument("--server", help="measure against this server (default: start 'kinegraph serve' on loopback)")
    p.add_argument("--token", help="agent token for --server")
    p.add_argument("--tracking-only", action="store_true",
                   help="only the skeleton rate (MediaPipe on a photographed person) beside the depth rate")
    p.add_argument("--photo", help="photograph for the tracking figures (default: the one 'make agent' installs)")
    p.set_defaults(func=cmd_bench)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except (CLIError, SourceError, NoSkeletonSource, TakeLocked, UploadRefused, ValueError, FileNotFoundError,
            PermissionError) as exc:
        print(f"kinegraph-capture {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
