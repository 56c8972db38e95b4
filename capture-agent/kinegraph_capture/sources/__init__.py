"""Sources of depth frames: OpenNI2 devices and .oni recordings, Kinect v1 through libfreenect (and fakenect dumps), recorded sequences, a synthetic camera."""

from __future__ import annotations

from pathlib import Path

from .base import EndOfStream, Source, SourceError


def open_source(spec: str, *, realtime: bool | None = None, seconds: float | None = None,
                skeleton: bool = True) -> Source:
    """A source from a command-line spec.

    ``openni`` (first OpenNI2 device), ``openni:<uri>``, ``freenect`` / ``freenect:<n>`` (a Kinect v1
    through libfreenect), ``fakenect:<dump folder>`` (a libfreenect dump replayed), a path ending in ``.oni``,
    ``synthetic`` / ``synthetic:depth-only``, or the path of a recorded ``.npz`` or folder.
    """
    if spec == "synthetic" or spec.startswith("synthetic:"):
        from .synthetic import SyntheticSource
        depth_only = spec.endswith(":depth-only")
        return SyntheticSource(seconds, skeleton=skeleton and not depth_only,
                               realtime=True if realtime is None else realtime)
    if spec == "openni" or spec.startswith("openni:"):
        from .openni import OpenNI2Source
        return OpenNI2Source(spec.partition(":")[2] or None)
    if spec == "freenect" or spec.startswith("freenect:"):
        from .freenect import FreenectSource
        n = spec.partition(":")[2] or "0"
        if not n.isdigit():
            raise SourceError(f"freenect:{n}: the Kinect's number must be an integer (freenect:0 is the first)")
        return FreenectSource(int(n))
    if spec.startswith("fakenect:"):
        from .freenect import FreenectSource
        folder = spec.partition(":")[2]
        if not folder:
            raise SourceError("fakenect: needs the dump folder, e.g. fakenect:/path/to/dump")
        return FreenectSource(dump=folder)
    if spec.endswith(".oni"):
        from .openni import OpenNI2Source
        return OpenNI2Source(path=spec, realtime=bool(realtime))
    if Path(spec).exists():
        from .recorded import RecordedSource
        return RecordedSource(spec, realtime=bool(realtime))
    raise SourceError(f"unknown source {spec!r}: use openni, openni:<uri>, freenect, freenect:<n>, "
                      "fakenect:<dump folder>, a .oni file, synthetic, "
                      "or a recorded .npz / folder")


__all__ = ["EndOfStream", "Source", "SourceError", "open_source"]
