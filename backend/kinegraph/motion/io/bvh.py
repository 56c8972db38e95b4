"""BVH motion capture: hierarchy, forward kinematics, metres, y up.

Reading
-------
``HIERARCHY`` gives a tree of joints, each with an ``OFFSET`` from its parent and
``CHANNELS`` (positions and/or rotations, in the order the file lists them).  ``MOTION`` gives
``Frames:``, ``Frame Time:`` and one line of channel values per frame.

Forward kinematics: a joint's local rotation is the product of its rotation channels in the
listed order (``Zrotation Yrotation Xrotation`` -> ``Rz @ Ry @ Rx``; degrees).  Its local
translation is its position channels when it has them (as in the Bandai-Namco files, where
every joint carries 6 channels whose positions equal the offsets, and the CMU root), else its
``OFFSET``.  World: ``R_j = R_parent @ R_local``, ``x_j = x_parent + R_parent @ t_local``.
End Sites carry no joint; the motion's joints are the named joints.

Units and axes
--------------
BVH files do not say their unit or up axis.  ``units.infer_unit`` measures whatever body parts
the skeleton has (legs, trunk, arms, shoulder and hip spans, the rest pose's height) on the
animated joints and snaps the combined scale to a unit; ``units.infer_up`` votes with the rest
pose, trunk and legs (see ``kinegraph.motion.io.units`` for the thresholds and why).  On the real
files (../shared/datasets/bvh) CMU 131_01/131_03 come out in CMU units (1/0.45 inch = 0.05644 m)
and Bandai-Namco in centimetres, both y up; video2bvh's export is z up in millimetres.  The
decision and its evidence are in ``meta["unit_inference"]`` / ``meta["up_inference"]``; the
options ``unit_scale`` and ``up`` override them.  Coordinates stay in the capture's world frame
(floor near y = 0), not a camera's.

The joints keep the file's names (``joint_set="bvh"``); ``Motion.to_kinect_v1()`` maps them
onto the Kinect v1 layout via ``joints.match_v1`` (``BVH_ALIASES``, then exporter vocabularies on
names without namespaces, rig prefixes, side conventions or case).  Names may hold spaces
(3ds Max Biped).  A file where fewer than ``MIN_V1_JOINTS`` of the 20 Kinect v1 joints are found
is refused with what was recognised.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from kinegraph.motion.io import budget
from kinegraph.motion.io.errors import ReaderError
from kinegraph.motion.io.text import decode_text, is_number, nominal_fps, stem
from kinegraph.motion.io import units
from kinegraph.motion.joints import KINECT_V1_NAMES, describe_match, get_joint_set
from kinegraph.motion.types import MAX_FRAMES, MAX_JOINTS, Motion

#: Decoding memory per joint and frame: FK's positions (24 B) and rotations (72 B), float64, twice
#: (temporaries), and the motion's float32 joints and confidences (13 B) -> the decode budget.
BYTES_PER_JOINT_FRAME = 208
#: Fewest Kinect v1 joints a BVH skeleton must map to.
MIN_V1_JOINTS = 10

_AXES = {"X": 0, "Y": 1, "Z": 2}


@dataclass
class _Joint:
    name: str
    parent: int
    offset: np.ndarray
    channels: list[str] = field(default_factory=list)


def looks_like(head: str) -> bool:
    """True when the first word is ``HIERARCHY``."""
    words = head.lstrip("\ufeff").split(None, 1)
    return bool(words) and words[0] == "HIERARCHY"


class _Tokens:
    def __init__(self, lines: list[str], source: str):
        self.toks = [(w, i + 1) for i, ln in enumerate(lines) for w in ln.split()]
        self.i = 0
        self.source = source

    def next(self, what: str) -> tuple[str, int]:
        if self.i >= len(self.toks):
            raise ReaderError(self.source, f"the file ends inside the hierarchy, expected {what} — truncated?")
        tok = self.toks[self.i]
        self.i += 1
        return tok

    def name(self, what: str) -> tuple[str, int]:
        """A joint name: the rest of its line up to an opening brace (3ds Max Biped names hold
        spaces: ``JOINT Bip01 L Thigh``)."""
        tok, line = self.next(what)
        parts = [tok]
        while self.i < len(self.toks) and self.toks[self.i][1] == line and self.toks[self.i][0] != "{":
            parts.append(self.toks[self.i][0])
            self.i += 1
        return " ".join(parts), line

    def expect(self, word: str) -> int:
        tok, line = self.next(repr(word))
        if tok != word:
            raise ReaderError(self.source, f"expected {word!r}, got {tok!r}", line=line)
        return line

    def number(self, what: str) -> float:
        tok, line = self.next(what)
        try:
            v = float(tok)
        except ValueError:
            raise ReaderError(self.source, f"expected a number for {what}, got {tok!r}", line=line) from None
        if not math.isfinite(v):
            raise ReaderError(self.source, f"non-finite {what} {tok!r}", line=line)
        return v


def _parse_hierarchy(tk: _Tokens) -> list[_Joint]:
    joints: list[_Joint] = []
    tk.expect("HIERARCHY")
    tok, line = tk.next("ROOT")
    if tok != "ROOT":
        raise ReaderError(tk.source, f"expected 'ROOT', got {tok!r}", line=line)
    stack: list[int] = []
    pending_root = True
    while True:
        if pending_root:
            name, line = tk.name("a joint name")
            joints.append(_Joint(name, -1, np.zeros(3)))
            if len(joints) > MAX_JOINTS:
                raise ReaderError(tk.source, f"more than {MAX_JOINTS} joints", line=line)
            stack.append(len(joints) - 1)
            tk.expect("{")
            pending_root = False
        tok, line = tk.next("OFFSET, CHANNELS, JOINT, End Site or '}'")
        cur = joints[stack[-1]] if stack else None
        if tok == "OFFSET" and cur is not None:
            cur.offset = np.array([tk.number("OFFSET x"), tk.number("OFFSET y"), tk.number("OFFSET z")])
        elif tok == "CHANNELS" and cur is not None:
            n = tk.number("the channel count")
            if n != int(n) or not 0 <= n <= 6:
                raise ReaderError(tk.source, f"channel count {n} is not 0..6", line=line)
            for _ in range(int(n)):
                ch, cl = tk.next("a channel name")
                if len(ch) != 9 or ch[0] not in "XYZ" or ch[1:] not in ("position", "rotation"):
                    raise ReaderError(tk.source, f"unknown channel {ch!r} (expected Xposition ... Zrotation)", line=cl)
                cur.channels.append(ch)
        elif tok == "JOINT" and cur is not None:
            name, nl = tk.name("a joint name")
            joints.append(_Joint(name, stack[-1], np.zeros(3)))
            if len(joints) > MAX_JOINTS:
                raise ReaderError(tk.source, f"more than {MAX_JOINTS} joints", line=nl)
            stack.append(len(joints) - 1)
            tk.expect("{")
        elif tok == "End" and cur is not None:
            tk.expect("Site")
            tk.expect("{")
            tk.expect("OFFSET")
            for axis in "xyz":
                tk.number(f"End Site OFFSET {axis}")
            tk.expect("}")
        elif tok == "}" and stack:
            stack.pop()
            if not stack:
                nxt, nl = tk.next("MOTION")
                if nxt == "ROOT":
                    pending_root = True
                    continue
                if nxt != "MOTION":
                    raise ReaderError(tk.source, f"expected 'MOTION' after the hierarchy, got {nxt!r}", line=nl)
                return joints
        else:
            raise ReaderError(tk.source, f"unexpected {tok!r} in the hierarchy", line=line)


def _rot(axis: int, deg: np.ndarray) -> np.ndarray:
    """Rotation matrices (F, 3, 3) about one axis by ``deg`` degrees."""
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    R = np.zeros(a.shape + (3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R[..., axis, axis] = 1.0
    R[..., i, i] = c
    R[..., j, j] = c
    R[..., i, j] = -s
    R[..., j, i] = s
    return R


def forward_kinematics(joints: list[_Joint], values: np.ndarray) -> np.ndarray:
    """World positions (F, J, 3) of the named joints from channel values (F, C), file units."""
    F = values.shape[0]
    pos = np.zeros((F, len(joints), 3))
    rot = np.zeros((F, len(joints), 3, 3))
    col = 0
    for k, jt in enumerate(joints):
        R = np.broadcast_to(np.eye(3), (F, 3, 3))
        t = np.broadcast_to(jt.offset, (F, 3)).copy()
        for ch in jt.channels:
            v = values[:, col]
            col += 1
            ax = _AXES[ch[0]]
            if ch.endswith("position"):
                t[:, ax] = v
            else:
                R = R @ _rot(ax, v)
        if jt.parent < 0:
            rot[:, k], pos[:, k] = R, t
        else:
            Rp = rot[:, jt.parent]
            rot[:, k] = Rp @ R
            pos[:, k] = pos[:, jt.parent] + np.einsum("fij,fj->fi", Rp, t)
    return pos


def rest_pose(joints: list[_Joint]) -> np.ndarray:
    """Positions (J, 3) of the bind pose, file units: every rotation zero, every joint at its
    ``OFFSET`` (position channels ignored: they animate, the offsets build the skeleton)."""
    rest = np.zeros((len(joints), 3))
    for k, jt in enumerate(joints):
        rest[k] = jt.offset + (rest[jt.parent] if jt.parent >= 0 else 0.0)
    return rest


def read(
    data: bytes,
    *,
    source: str,
    name: str | None = None,
    unit_scale: float | str | None = None,
    up: str = "auto",
) -> list[Motion]:
    """Read a BVH file.

    Parameters
    ----------
    unit_scale : float or str, optional
        Metres per file unit, or a unit name (``m``, ``cm``, ``mm``, ``inch``, ``ft``, ``cmu``...);
        by default (``None`` or ``"auto"``) inferred from the skeleton (``units.infer_unit``).
    up : {"auto", "y", "z", "x", "-y", "-z", "-x"}
        The file's up axis; "auto" infers it from the rest pose, trunk and legs (``units.infer_up``).

    Returns
    -------
    motions : list of one Motion
        ``joint_set="bvh"``, the file's joint names, positions (F, J, 3) in metres, y up.
        ``meta`` holds ``unit``, ``unit_scale``, ``frame_time_s``, ``up_axis``, ``height_m``,
        ``unit_inference`` and ``up_inference`` (decision, evidence) and ``joint_match``.
    """
    given_unit = units.parse_unit(unit_scale, "unit_scale")
    up = units.parse_up(up, "up")
    text = decode_text(data, source)
    lines = text.splitlines()
    header_end = next((i for i, ln in enumerate(lines) if ln.strip().startswith("Frame Time")), len(lines) - 1)
    tk = _Tokens(lines[: header_end + 1], source)
    joints = _parse_hierarchy(tk)
    nchan = sum(len(j.channels) for j in joints)
    # after MOTION: "Frames: n" and "Frame Time: dt" (tokens), then one line per frame
    tok, line = tk.next("'Frames:'")
    if tok != "Frames:":
        raise ReaderError(source, f"expected 'Frames:', got {tok!r}", line=line)
    n = tk.number("the frame count")
    if n != int(n) or n < 1:
        raise ReaderError(source, f"frame count {n} must be a positive integer", line=line)
    n = int(n)
    if n > MAX_FRAMES:
        raise ReaderError(source, f"{n} frames is more than the limit of {MAX_FRAMES}; split the take", line=line)
    t1, line = tk.next("'Frame Time:'")
    t2, _ = tk.next("'Frame Time:'")
    if (t1, t2) != ("Frame", "Time:"):
        raise ReaderError(source, f"expected 'Frame Time:', got {t1 + ' ' + t2!r}", line=line)
    frame_time = tk.number("the frame time")
    if not 0 < frame_time <= 1:
        raise ReaderError(source, f"frame time {frame_time} s must be in (0, 1]", line=line)
    # the memory of channels x frames and of forward kinematics (positions and rotations of every
    # joint, float64, and their temporaries), known from the header before any frame is parsed
    budget.check(source, f"{n} frames of {len(joints)} joints and {nchan} channels", n * (8 * nchan + BYTES_PER_JOINT_FRAME * len(joints)))
    first_data = line  # data lines follow the Frame Time line
    rows = [(i + 1, ln) for i, ln in enumerate(lines[first_data:], start=first_data) if ln.strip()]
    if len(rows) < n:
        raise ReaderError(source, f"the header declares {n} frames but {len(rows)} follow — the file looks truncated", line=len(lines))
    if len(rows) > n:
        raise ReaderError(source, f"{len(rows)} frame lines follow but the header declares {n}", line=rows[n][0])
    values = np.empty((n, nchan))
    for r, (no, ln) in enumerate(rows):
        fields = ln.split()
        if len(fields) != nchan:
            trunc = " — the file looks truncated" if r == n - 1 and len(fields) < nchan else ""
            raise ReaderError(source, f"{len(fields)} values, expected {nchan} (one per channel){trunc}", line=no, frame=r)
        try:
            values[r] = [float(x) for x in fields]
        except ValueError:
            bad = next(x for x in fields if not is_number(x))
            raise ReaderError(source, f"non-numeric value {bad[:40]!r}", line=no) from None
        if not np.isfinite(values[r]).all():
            raise ReaderError(source, "non-finite channel value (NaN or inf)", line=no)
    names = tuple(j.name for j in joints)
    if len(set(names)) != len(names):
        dup = next(x for x in names if names.count(x) > 1)
        raise ReaderError(source, f"joint name {dup!r} appears twice")
    jset = get_joint_set("bvh", names)
    found = [v1 for v1, i in zip(KINECT_V1_NAMES, jset.to_v1) if i >= 0]
    if len(found) < MIN_V1_JOINTS:
        listed = ", ".join(names[:40]) + (" ..." if len(names) > 40 else "")
        raise ReaderError(
            source,
            f"only {len(found)} of the 20 Kinect v1 joints are recognised (at least {MIN_V1_JOINTS} are needed to "
            f"compare motions): recognised {describe_match(names, jset.to_v1)}; the file's joints: {listed}. "
            "Rename the joints in the exporter to a common rig (Mixamo, HumanIK, Biped, Biovision ...) or "
            "extend kinegraph.motion.joints.BVH_ALIASES with this skeleton's names",
        )
    pos = forward_kinematics(joints, values)
    rest = rest_pose(joints)
    if given_unit is None:
        unit, scale, unit_ev = units.infer_unit(pos, jset.to_v1, rest)
        if unit is None:
            raise ReaderError(source, "cannot tell the length unit: no body part could be measured; "
                                      + units.fix_hint("unit_scale", "cm"))
    else:
        unit, scale = given_unit
        unit_ev = {"by": "option unit_scale"}
    if up == "auto":
        up_axis, up_ev = units.infer_up(pos, jset.to_v1, rest)
    else:
        up_axis, up_ev = up, {"by": "option up"}
    pos = units.to_y_up(pos * scale, up_axis)
    tall = units.height(pos)
    lo, hi = units.PLAUSIBLE_HEIGHT_M
    if not lo <= tall <= hi:
        unit_ev = {**unit_ev, "warning": f"the figure is {tall:.2f} m tall; if that is wrong, " + units.fix_hint("unit_scale", "cm")}
    motion = Motion.from_joints(
        pos,
        nominal_fps(np.array([0, round(frame_time * 1e6)]), 1.0 / frame_time),
        name=name or stem(source),
        valid=np.ones(n, bool),
        timestamps_us=np.round(np.arange(n) * frame_time * 1e6).astype(np.int64),
        joint_set="bvh",
        joint_names=names,
        sensor="mocap",
        source=source,
        meta={"format": "bvh", "unit": unit, "unit_scale": scale, "frame_time_s": frame_time, "up_axis": up_axis,
              "height_m": round(tall, 3), "unit_inference": unit_ev, "up_inference": up_ev,
              "joint_match": describe_match(names, jset.to_v1)},
    )
    return [motion]
