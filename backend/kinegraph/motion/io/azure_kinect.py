"""Azure Kinect body tracking JSON (the k4abt SDK's ``offline_processor`` sample and its kin).

Layout::

    {"k4abt_sdk_version": "1.1.2", "joint_names": ["PELVIS", ..., "EAR_RIGHT"],
     "frames": [{"frame_id": 0, "timestamp_usec": 1000000, "num_bodies": 1,
                 "bodies": [{"body_id": 1,
                             "joint_positions": [[x, y, z] x 32],      millimetres
                             "joint_orientations": [[w, x, y, z] x 32],
                             "confidence_level": [0..3 x 32]}]}]}   (optional)

Depth-camera space: millimetres, x right, y *down*, z forward.  Positions become metres and are
turned 180° about the optical axis, (x, y, z) -> (-x, -y, z): y up and z still the distance
from the sensor, as in Kinect v1/v2 camera space (a proper rotation, so left stays left).
``joint_names`` (when present) orders the joints; ``confidence_level`` (NONE 0, LOW 1,
MEDIUM 2, HIGH 3) becomes ``joint_conf`` 0, 1, 2, 2; without it tracked joints are 2.  Bodies
are told apart by ``body_id``; option ``body`` chooses which become motions (``bodies.choose``).
"""

from __future__ import annotations

import json

import numpy as np

from kinegraph.motion.io import bodies as bodies_mod
from kinegraph.motion.io.errors import ReaderError
from kinegraph.motion.io.text import check_frames, check_timestamps, decode_text, nominal_fps, stem
from kinegraph.motion.joints import AZURE_KINECT_NAMES
from kinegraph.motion.types import Motion

NJ = len(AZURE_KINECT_NAMES)
#: The SDK's names (K4ABT_JOINT_* without the prefix) in its order.
SDK_NAMES = (
    "PELVIS", "SPINE_NAVEL", "SPINE_CHEST", "NECK",
    "CLAVICLE_LEFT", "SHOULDER_LEFT", "ELBOW_LEFT", "WRIST_LEFT", "HAND_LEFT", "HANDTIP_LEFT", "THUMB_LEFT",
    "CLAVICLE_RIGHT", "SHOULDER_RIGHT", "ELBOW_RIGHT", "WRIST_RIGHT", "HAND_RIGHT", "HANDTIP_RIGHT", "THUMB_RIGHT",
    "HIP_LEFT", "KNEE_LEFT", "ANKLE_LEFT", "FOOT_LEFT", "HIP_RIGHT", "KNEE_RIGHT", "ANKLE_RIGHT", "FOOT_RIGHT",
    "HEAD", "NOSE", "EYE_LEFT", "EAR_LEFT", "EYE_RIGHT", "EAR_RIGHT",
)
_CONF = np.array([0, 1, 2, 2], np.uint8)


def looks_like(head: str) -> bool:
    """A JSON object whose first kilobytes mention ``frames`` and ``joint_positions`` or k4abt."""
    h = head.lstrip("\ufeff \t\r\n")
    return h.startswith("{") and '"frames"' in h and ('"joint_positions"' in h or '"k4abt_sdk_version"' in h)


def _order(names, source: str) -> np.ndarray:
    """Index into the file's joints of each SDK joint."""
    if names is None:
        return np.arange(NJ)
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise ReaderError(source, "'joint_names' must be a list of joint names")
    upper = [n.strip().upper().removeprefix("K4ABT_JOINT_") for n in names]
    missing = [n for n in SDK_NAMES if n not in upper]
    if missing or len(names) != NJ:
        raise ReaderError(source, f"'joint_names' lists {len(names)} joints; the Azure Kinect body tracker has {NJ} "
                                  f"({', '.join(SDK_NAMES[:4])} ...){'; missing ' + ', '.join(missing[:6]) if missing else ''}")
    return np.array([upper.index(n) for n in SDK_NAMES])


def read(data: bytes, *, source: str, name: str | None = None, body=None) -> list[Motion]:
    """Read an Azure Kinect body-tracking JSON file.

    Parameters
    ----------
    body : "main", "all" or int, optional
        Which bodies become motions (see ``kinegraph.motion.io.bodies``); the main actor by default.

    Returns
    -------
    motions : list of Motion
        ``joint_set="azure_kinect"`` (32 joints), metres, y up.
    """
    choice = bodies_mod.parse_body(body, "body")
    try:
        doc = json.loads(decode_text(data, source))
    except json.JSONDecodeError as exc:
        raise ReaderError(source, f"not valid JSON: {exc.msg}", line=exc.lineno) from None
    if not isinstance(doc, dict) or not isinstance(doc.get("frames"), list):
        raise ReaderError(source, "expected a JSON object with a 'frames' list (Azure Kinect body tracking output)")
    order = _order(doc.get("joint_names"), source)
    frames = doc["frames"]
    F = len(frames)
    check_frames(F, source)
    t_us = np.zeros(F, np.int64)
    tracks: dict[str, bodies_mod.Track] = {}
    for f, fr in enumerate(frames):
        if not isinstance(fr, dict) or not isinstance(fr.get("bodies", []), list):
            raise ReaderError(source, "a frame must be an object with a 'bodies' list", frame=f)
        ts = fr.get("timestamp_usec", f * 1e6 / 30)
        if not isinstance(ts, (int, float)) or isinstance(ts, bool) or not np.isfinite(ts):
            raise ReaderError(source, f"timestamp_usec {ts!r} is not a number", frame=f)
        t_us[f] = round(ts)
        for b in fr.get("bodies", []):
            if not isinstance(b, dict) or "joint_positions" not in b:
                raise ReaderError(source, "a body must be an object with 'joint_positions'", frame=f)
            bid = str(b.get("body_id", 0))
            try:
                p = np.asarray(b["joint_positions"], dtype=np.float64)
            except (TypeError, ValueError):
                raise ReaderError(source, f"body {bid}: 'joint_positions' must be {NJ} [x, y, z] lists of numbers", frame=f) from None
            if p.shape != (NJ, 3):
                raise ReaderError(source, f"body {bid}: 'joint_positions' has shape {p.shape}, expected ({NJ}, 3)", frame=f)
            if not np.isfinite(p).all():
                raise ReaderError(source, f"body {bid}: non-finite joint position", frame=f)
            conf = np.full(NJ, 2, np.uint8)
            if "confidence_level" in b:
                try:
                    c = np.asarray(b["confidence_level"], dtype=np.int64)
                except (TypeError, ValueError):
                    c = np.array([])
                if c.shape != (NJ,) or not ((c >= 0) & (c <= 3)).all():
                    raise ReaderError(source, f"body {bid}: 'confidence_level' must be {NJ} integers 0..3", frame=f)
                conf = _CONF[c[order]]
            t = tracks.get(bid)
            if t is None:
                t = tracks[bid] = bodies_mod.Track.empty(bid, F, NJ)
            if t.present[f]:
                raise ReaderError(source, f"body {bid} appears twice", frame=f)
            q = p[order] * 1e-3
            t.joints[f] = np.stack([-q[:, 0], -q[:, 1], q[:, 2]], axis=-1)
            t.conf[f] = conf
            t.present[f] = bool((q != 0).any())
    t_us -= t_us[0]
    check_timestamps(t_us, source, list(range(1, F + 1)))
    ordered = sorted((t for t in tracks.values() if t.present.any()), key=lambda t: int(np.argmax(t.present)))
    picked, evidence = bodies_mod.choose(ordered, choice, source)
    base = name or stem(source)
    out = []
    for k, t, a, b in bodies_mod.spans(ordered, picked):
        ts = t_us[a:b] - t_us[a]
        out.append(Motion.from_joints(
            t.joints[a:b],
            nominal_fps(ts, 30.0),
            name=bodies_mod.motion_name(base, picked, choice, k),
            valid=t.present[a:b],
            joint_conf=np.where(t.present[a:b, None], t.conf[a:b], 0).astype(np.uint8),
            timestamps_us=ts,
            joint_set="azure_kinect",
            sensor="azure_kinect",
            source=source,
            meta={"format": "azure_kinect", "unit": "mm", "unit_scale": 0.001,
                  "unit_inference": {"by": "format: k4abt positions are millimetres"},
                  "up_axis": "-y", "up_inference": {"by": "format: k4abt depth-camera space is y down; turned 180° about z"},
                  "sdk_version": str(doc.get("k4abt_sdk_version", "")), "body_index": k, "body_id": t.body_id,
                  "first_frame": a, "bodies": evidence},
        ))
    return out
