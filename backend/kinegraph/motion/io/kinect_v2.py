"""Kinect v2 skeleton dumps as CSV: a timestamp and 25 x (x, y, z, state) per line.

Layout: 101 fields per line, comma (a trailing comma is allowed) or whitespace separated, an
optional header line; joints in the Kinect v2 SDK order (``joints.KINECT_V2_NAMES``: SpineBase,
SpineMid, Neck, Head, ShoulderLeft ... ThumbRight); ``state`` is the SDK's TrackingState
(0 not tracked, 1 inferred, 2 tracked), kept as ``joint_conf``.  Lines whose joints are all
zero or all not tracked are invalid frames.

The dumps come from many small recorders, so two things are inferred and reported in ``meta``:
- the *time unit* of the first column, from the median step between lines: of seconds,
  milliseconds, microseconds and 100-ns ticks (``TimeSpan``/``RelativeTime``) the one making the
  step nearest a Kinect v2 body frame (1/30 s); option ``time_unit`` overrides it;
- the *length unit*: camera space is metres, but some recorders write millimetres;
  ``units.infer_unit`` decides, option ``unit_scale`` overrides it.
Camera space is y up (the SDK's), so the axes are kept.
"""

from __future__ import annotations

import math

import numpy as np

from kinegraph.motion.io import units
from kinegraph.motion.io.errors import ReaderError
from kinegraph.motion.io.text import check_frames, check_timestamps, decode_text, is_number, nominal_fps, numeric_table, split_lines, stem
from kinegraph.motion.joints import KINECT_V2
from kinegraph.motion.types import Motion

NJ = 25
NCOLS = 1 + 4 * NJ
LAYOUT = "timestamp, then x y z state for each of the 25 Kinect v2 joints"
#: Time units of the first column, microseconds per unit.
TIME_UNITS = {"s": 1e6, "ms": 1e3, "us": 1.0, "ticks": 0.1}
_FRAME_US = 1e6 / 30


def _fields(line: str) -> list[str]:
    ln = line.strip()
    if "," in ln:
        return [f.strip() for f in ln.rstrip(",").split(",")]
    return ln.split()


def _data_row(fields: list[str]) -> bool:
    if len(fields) != NCOLS or not all(is_number(x) for x in fields):
        return False
    return all(float(fields[1 + 4 * j + 3]) in (0.0, 1.0, 2.0) for j in range(NJ))


def looks_like(head: str) -> bool:
    """True when the first (or, after a header, the second) line has 101 numeric fields whose
    every fourth, from the fifth, is a tracking state 0, 1 or 2."""
    lines = [ln for ln in head.splitlines() if ln.strip()]
    if len(lines) > 1:
        lines = lines[:-1]  # the sniffed head may cut the last line short
    if not lines:
        return False
    first = _fields(lines[0])
    if _data_row(first):
        return True
    return len(lines) > 1 and not all(is_number(x) for x in first) and _data_row(_fields(lines[1]))


def read(data: bytes, *, source: str, name: str | None = None, unit_scale=None, time_unit: str | None = None) -> list[Motion]:
    """Read one Kinect v2 CSV dump.

    Parameters
    ----------
    unit_scale : float or str, optional
        Metres per file unit or a unit name; inferred by default (``units.infer_unit``).
    time_unit : {"s", "ms", "us", "ticks"}, optional
        Unit of the timestamp column; inferred by default.

    Returns
    -------
    motions : list of one Motion
        ``joint_set="kinect_v2"`` (25 joints), metres, y up; ``meta`` holds the unit and time-unit
        decisions with their evidence.
    """
    given = units.parse_unit(unit_scale, "unit_scale")
    if time_unit is not None and str(time_unit).strip().lower() not in ("", "auto"):
        tu = str(time_unit).strip().lower()
        if tu not in TIME_UNITS:
            raise ValueError(f"time_unit: {time_unit!r} is not one of {', '.join(TIME_UNITS)}")
    else:
        tu = None
    lines = split_lines(decode_text(data, source))
    if lines and not all(is_number(x) for x in _fields(lines[0][1])):
        lines = lines[1:]  # the header
    check_frames(len(lines), source)
    norm = [(no, ",".join(_fields(ln))) for no, ln in lines]
    table = numeric_table(norm, source, NCOLS, sep=",", layout=LAYOUT, last_line=lines[-1][0])
    j4 = table[:, 1:].reshape(-1, NJ, 4)
    state = j4[:, :, 3]
    bad = ~np.isin(state, (0, 1, 2))
    if bad.any():
        r, j = map(int, np.argwhere(bad)[0])
        raise ReaderError(source, f"tracking state {state[r, j]:g} of joint {KINECT_V2.names[j]} is not 0, 1 or 2 ({LAYOUT})", line=lines[r][0])
    xyz = j4[:, :, :3]
    valid = ~((xyz == 0).all(axis=(1, 2)) | (state == 0).all(axis=1))
    if not valid.any():
        raise ReaderError(source, "no frame has a tracked skeleton (every joint is zero or not tracked)")
    t_raw = table[:, 0]
    steps = np.diff(t_raw)
    step = float(np.median(steps[steps > 0])) if (steps > 0).any() else 0.0
    if tu is None:
        if step > 0:
            tu = min(TIME_UNITS, key=lambda u: abs(math.log(step * TIME_UNITS[u] / _FRAME_US)))
            time_ev = {"by": "median step", "median_step": step, "fps_if": round(1e6 / (step * TIME_UNITS[tu]), 2)}
        else:
            tu, time_ev = "ms", {"by": "no distinct timestamps: 30 fps assumed"}
    else:
        time_ev = {"by": "option time_unit"}
    t_us = np.round((t_raw - t_raw[0]) * TIME_UNITS[tu]).astype(np.int64)
    check_timestamps(t_us, source, [no for no, _ in lines])
    if given is None:
        tracked = np.where((state > 0)[..., None], xyz, np.nan)  # untracked joints measure nothing
        unit, scale, unit_ev = units.infer_unit(tracked[valid], KINECT_V2.to_v1)
        if unit is None:
            raise ReaderError(source, "cannot tell the length unit: no body part could be measured; " + units.fix_hint("unit_scale", "m"))
    else:
        (unit, scale), unit_ev = given, {"by": "option unit_scale"}
    motion = Motion.from_joints(
        xyz * scale,
        nominal_fps(t_us, 30.0) if step > 0 else 30.0,
        name=name or stem(source),
        valid=valid,
        joint_conf=np.where(valid[:, None], state, 0).astype(np.uint8),
        timestamps_us=t_us if step > 0 else None,
        joint_set="kinect_v2",
        sensor="kinect_v2",
        source=source,
        meta={"format": "kinect_v2_csv", "unit": unit, "unit_scale": scale, "unit_inference": unit_ev,
              "up_axis": "y", "up_inference": {"by": "format: Kinect v2 camera space is y up"},
              "time_unit": tu, "time_inference": time_ev, "start_time": float(t_raw[0]),
              "untracked_frames": int((~valid).sum())},
    )
    return [motion]
