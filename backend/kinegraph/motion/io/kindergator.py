"""Kinder-Gator CSV (Aloba et al. 2018): Kinect v1 skeletons with a header row.

Layout (``../shared/datasets/kinect_v1/kindergator``)::

    Timestamp,HipCenterX,HipCenterY,HipCenterZ,...,FootRightZ,User-ID,Action,
    36893147.6544,0.0172272,0.140475,3.321905,...,565,Raise-your-arm-to-one-side,

The timestamp is in milliseconds, read from the PC clock at the Windows timer's 15.6 ms
granularity: steps of 0-62 ms, median 32 ms, yet (F - 1) / duration is 30.0 Hz on every
file, the Kinect v1 rate, which becomes the nominal fps.  Coordinates are
metres in Kinect camera space (y up, z away from the sensor); lines end with a trailing comma.
Columns are found by name, so a file with the same columns in another order reads the same.
The sensor gives no per-joint confidence: joints of valid frames are "tracked" (2).
"""

from __future__ import annotations

import numpy as np

from kinegraph.motion.io.errors import ReaderError
from kinegraph.motion.io.text import check_frames, check_timestamps, decode_text, is_number, nominal_fps, split_lines, stem
from kinegraph.motion.joints import KINECT_V1_NAMES
from kinegraph.motion.types import Motion

#: Most header columns accepted (the layout has 63; room for a few added by other exporters).
MAX_COLUMNS = 1024
#: Nominal rate of the Kinect v1 skeleton stream (Hz), used when timestamps cannot tell.
KINECT_V1_FPS = 30.0


def looks_like(head: str) -> bool:
    """True when the first line is a Kinder-Gator header."""
    first = head.lstrip("\ufeff").split("\n", 1)[0].strip()
    return first.startswith("Timestamp,") and "HipCenterX" in first


def read(data: bytes, *, source: str, name: str | None = None) -> list[Motion]:
    """Read one Kinder-Gator take.

    Returns
    -------
    motions : list of one Motion
        Kinect v1 joints (F, 20, 3); ``meta`` holds ``user_id``, ``action`` and
        ``start_time_us`` (the first timestamp; ``timestamps_us`` start at 0).
    """
    end = data.find(b"\n")
    first = data[: end if end >= 0 else len(data)]
    n_cols = first.count(b",") + 1 - first.rstrip().endswith(b",")  # counted in the bytes, before decoding them
    if n_cols > MAX_COLUMNS:
        raise ReaderError(source, f"the header has {n_cols:,} columns; a Kinder-Gator file has {len(KINECT_V1_NAMES) * 3 + 3} "
                                  f"(Timestamp, X Y Z of 20 joints, User-ID, Action), at most {MAX_COLUMNS} accepted", line=1)
    lines = split_lines(decode_text(data, source))
    header_no, header = lines[0]
    n_cols = header.count(",") + 1 - header.rstrip().endswith(",")  # counted before splitting a hostile header
    if n_cols > MAX_COLUMNS:
        raise ReaderError(source, f"the header has {n_cols:,} columns; a Kinder-Gator file has {len(KINECT_V1_NAMES) * 3 + 3} "
                                  f"(Timestamp, X Y Z of 20 joints, User-ID, Action), at most {MAX_COLUMNS} accepted", line=header_no)
    cols = [c.strip() for c in header.split(",")]
    if cols and cols[-1] == "":
        cols = cols[:-1]
    if not cols or cols[0] != "Timestamp":
        raise ReaderError(source, f"expected a header starting 'Timestamp,HipCenterX,...', got {header[:60]!r}", line=header_no)
    index = {c: i for i, c in enumerate(cols)}
    try:
        coord_cols = [index[f"{j}{a}"] for j in KINECT_V1_NAMES for a in "XYZ"]
    except KeyError as exc:
        raise ReaderError(source, f"header lacks column {exc.args[0]!r} (need X, Y, Z of the 20 Kinect v1 joints)", line=header_no) from None
    uid_col, act_col = index.get("User-ID"), index.get("Action")
    rows = lines[1:]
    check_frames(len(rows), source)
    n = len(cols)
    last_line = lines[-1][0]
    F = len(rows)
    t_ms = np.empty(F, dtype=np.float64)
    xyz = np.empty((F, 60), dtype=np.float64)
    user = action = None
    for r, (no, ln) in enumerate(rows):
        fields = ln.rstrip().split(",")
        if len(fields) == n + 1 and fields[-1].strip() == "":
            fields = fields[:-1]
        if len(fields) != n:
            trunc = " — the file looks truncated" if no == last_line and len(fields) < n else ""
            raise ReaderError(source, f"{len(fields)} columns, expected {n} as in the header{trunc}", line=no)
        try:
            t_ms[r] = float(fields[0])
            xyz[r] = [float(fields[c]) for c in coord_cols]
        except ValueError:
            bad = next(fields[c] for c in [0, *coord_cols] if not is_number(fields[c]))
            raise ReaderError(source, f"non-numeric value {bad.strip()[:40]!r} in a timestamp/coordinate column", line=no) from None
        if not (np.isfinite(t_ms[r]) and np.isfinite(xyz[r]).all()):
            raise ReaderError(source, "non-finite value (NaN or inf): coordinates must be finite numbers", line=no)
        if r == 0:
            user = fields[uid_col].strip() if uid_col is not None else None
            action = fields[act_col].strip() if act_col is not None else None
    t_us = np.round(t_ms * 1000.0).astype(np.int64)
    check_timestamps(t_us, source, [no for no, _ in rows])
    meta: dict = {"format": "kindergator", "start_time_us": int(t_us[0])}
    if user:
        meta["user_id"] = user
    if action:
        meta["action"] = action
    motion = Motion.from_joints(
        xyz.reshape(F, 20, 3),
        nominal_fps(t_us, KINECT_V1_FPS),
        name=name or (action.replace("-", " ") if action else stem(source)),
        timestamps_us=t_us - t_us[0],
        sensor="kinect_v1",
        source=source,
        meta=meta,
    )
    return [motion]

