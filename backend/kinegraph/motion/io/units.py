"""Length unit and up axis of a skeleton that does not say them (BVH, generic CSV dumps).

Unit
----
Every body part a skeleton has is a ruler.  ``MEASURES`` lists them with the length of an adult's
part (joint centre to joint centre, metres): legs (hip -> knee -> ankle), trunk (hip centre ->
shoulder centre), arms (shoulder -> elbow -> wrist), shoulder and hip spans, and -- with no joint
names at all -- the extent of the rest pose.  Each measure found (median over frames, in file
units) implies a scale ``typical_m / length``; the log-scales are combined by a weighted median
(one odd measure, a long neck bone or a missing joint, cannot move it) and the combined scale
snaps to the nearest of ``UNITS``.  The evidence -- every measure's length, implied scale and
the runner-up unit -- goes to ``meta["unit_inference"]``.

Why these numbers:
- *typical lengths* are the medians over eleven adult skeletons of the project's real test files
  (BVH: CMU 131, Bandai-Namco, Mixamo, MocapBank, Biovision, video2bvh; Kinect v1: Kinder-Gator
  p565/p577, MSRC-12 p06/p19, UTKinect s01), in metres once read: legs 0.84 (range 0.79-1.02),
  trunk 0.42 (0.32-0.58), arms 0.48 (0.44-0.56), shoulder span 0.33 (0.21-0.37), hip span 0.16
  (0.13-0.25); rest-pose height 1.55 (1.28-1.78, BVH only).  Legs agree with Winter's segment
  proportions (thigh + shank 0.49 H: 0.83 m for a 1.70 m adult).
- *weights* follow how much a part varies between skeleton conventions: legs (2) and trunk (1.5)
  are bones between well-defined joints; arms (1) differ by where "shoulder" sits (clavicle or
  joint); spans (0.5) and the rest-pose extent (0.5) depend most on the rig.
- *snapping*: neighbouring candidate units are at least a factor 1.77 apart (cmu units 5.64 cm vs
  dm), body proportions of adults vary by less than ±25 %, so the nearest unit is unambiguous for
  adults; a ``margin`` (log-distance to the runner-up over log-distance to the winner) below 1.5
  is reported as ``"ambiguous": true`` in the evidence.

Up axis
-------
Votes, each a median direction over frames in file coordinates: the rest pose (hips -> head, or
the longest extent of the bind pose when no joint is named; weight 2, since a rest pose stands
upright whatever the animation does -- but only when it stands along +y or +z, the two
conventions: Bandai-Namco's bind pose lies along x and its rotations stand it up), the trunk
(hips -> shoulder centre / head / spine, 1) and the legs (ankles -> hips, 1).  The axis of the largest component of the weighted sum wins when it
holds at least ``UP_DOMINANCE`` (0.8) of the sum's length, i.e. the body's axis is within 37° of
it; otherwise the file is taken as y up (the BVH convention) and the evidence says it was unclear.
0.8 turns a z-up file whose figure leans 30° forward, and leaves a rest pose standing along y
with a take lying along z (a tie: 2 against 1 + 1) unclear, hence y up.  Trunk and legs that
agree on z and also point away from the rest pose's y (y component below zero) do outvote it.
Option ``up`` settles any case.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Candidate length units (name, metres per file unit).
UNITS: tuple[tuple[str, float], ...] = (
    ("m", 1.0),
    ("dm", 0.1),
    ("cm", 0.01),
    ("mm", 0.001),
    ("inch", 0.0254),
    ("ft", 0.3048),
    ("cmu", 0.0254 / 0.45),
)
UNIT_NAMES = tuple(u for u, _ in UNITS)

#: Share of the vote's length the up axis must hold (cos 37°).
UP_DOMINANCE = 0.8
#: A figure outside this height (metres) after the unit is chosen is flagged in the evidence.
PLAUSIBLE_HEIGHT_M = (0.9, 2.4)

# Kinect v1 indices
_HC, _SP, _SC, _HD = 0, 1, 2, 3
_SL, _EL, _WL = 4, 5, 6
_SR, _ER, _WR = 8, 9, 10
_HL, _KL, _AL = 12, 13, 14
_HR, _KR, _AR = 16, 17, 18


@dataclass(frozen=True)
class Measure:
    """A body part used as a ruler: alternative Kinect v1 joint chains, adult length, weight."""

    name: str
    chains: tuple[tuple[int, ...], ...]
    typical_m: float
    weight: float


MEASURES: tuple[Measure, ...] = (
    Measure("legs", ((_HL, _KL, _AL), (_HR, _KR, _AR)), 0.84, 2.0),
    Measure("trunk", ((_HC, _SC),), 0.42, 1.5),
    Measure("arms", ((_SL, _EL, _WL), (_SR, _ER, _WR)), 0.48, 1.0),
    Measure("shoulder_span", ((_SL, _SR),), 0.33, 0.5),
    Measure("hip_span", ((_HL, _HR),), 0.16, 0.5),
)
#: Rest-pose height (lowest to highest joint along the up axis) of an adult, metres.
REST_HEIGHT_M = 1.55
REST_WEIGHT = 0.5


def parse_unit(value, option: str = "unit_scale") -> tuple[str, float] | None:
    """``None``/``"auto"`` -> None (infer); a unit name (``"cm"``) or a positive number of metres
    per file unit (``0.01``, ``"0.01"``) -> (name, scale).  Anything else is a ``ValueError``
    naming ``option``."""
    if value is None or (isinstance(value, str) and value.strip().lower() in ("", "auto")):
        return None
    if isinstance(value, str):
        v = value.strip().lower()
        for u, s in UNITS:
            if v == u:
                return u, s
        try:
            x = float(v)
        except ValueError:
            raise ValueError(f"{option}: {value!r} is neither a unit ({', '.join(UNIT_NAMES)}) nor a positive number "
                             f"of metres per file unit (e.g. 0.01 for centimetres)") from None
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        x = float(value)
    else:
        raise ValueError(f"{option}: expected a unit name or a number, got {type(value).__name__}")
    if not (math.isfinite(x) and x > 0):
        raise ValueError(f"{option}: must be a positive number of metres per file unit (e.g. 0.01 for centimetres), got {value!r}")
    return "given", x


UP_CHOICES = ("auto", "y", "z", "x", "-y", "-z", "-x")


def parse_up(value, option: str = "up") -> str:
    """``"auto"`` (default) or the file's up axis ``y``, ``z``, ``x``, ``-y``, ``-z``, ``-x``."""
    if value is None:
        return "auto"
    v = str(value).strip().lower()
    if v in ("", "auto"):
        return "auto"
    if v.startswith("+"):
        v = v[1:]
    if v not in UP_CHOICES:
        raise ValueError(f"{option}: {value!r} is not an axis; use one of {', '.join(UP_CHOICES)}")
    return v


def _chain_length(pos: np.ndarray, to_v1: tuple[int, ...], chain: tuple[int, ...]) -> float | None:
    idx = [to_v1[k] for k in chain]
    if any(i < 0 for i in idx):
        return None
    seg = sum(np.linalg.norm(pos[:, a] - pos[:, b], axis=-1) for a, b in zip(idx, idx[1:]))
    seg = seg[np.isfinite(seg)]  # NaN marks a joint not tracked in that frame
    v = float(np.median(seg)) if seg.size else 0.0
    return v if v > 0 and math.isfinite(v) else None


def measure(pos: np.ndarray, to_v1: tuple[int, ...], rest: np.ndarray | None = None) -> dict[str, float]:
    """Lengths in file units of the ``MEASURES`` a skeleton has (mean over the chains found), and
    ``rest_height`` from the rest pose ``rest`` (J, 3) when given.

    Parameters
    ----------
    pos : ndarray of shape (F, J, 3)
        Joint positions in file units (valid frames only; NaN where a joint is not tracked).
    to_v1 : tuple of 20 int
        Index of each Kinect v1 joint in ``pos`` or -1.
    rest : ndarray of shape (J, 3), optional
        The rest (bind) pose, file units.
    """
    out: dict[str, float] = {}
    for m in MEASURES:
        found = [x for c in m.chains if (x := _chain_length(pos, to_v1, c)) is not None]
        if found:
            out[m.name] = float(np.mean(found))
    if rest is not None and len(rest) >= 2:
        up = _axis_of(_rest_vector(rest, to_v1))
        h = float(np.ptp(rest[:, abs(up) - 1]))
        if h > 0 and math.isfinite(h):
            out["rest_height"] = h
    return out


def infer_unit(pos: np.ndarray, to_v1: tuple[int, ...], rest: np.ndarray | None = None) -> tuple[str, float, dict]:
    """(unit name, metres per unit, evidence); unit ``None`` when nothing is measurable."""
    lengths = measure(pos, to_v1, rest)
    typical = {m.name: (m.typical_m, m.weight) for m in MEASURES}
    typical["rest_height"] = (REST_HEIGHT_M, REST_WEIGHT)
    named = [k for k in lengths if k != "rest_height"]
    use = named if named else list(lengths)  # the rest pose alone only when no part is named
    if not use:
        return None, float("nan"), {"by": "nothing measurable", "measures": {}}
    logs = np.array([math.log(typical[k][0] / lengths[k]) for k in use])
    w = np.array([typical[k][1] for k in use])
    order = np.argsort(logs)
    cum = np.cumsum(w[order])
    combined = float(logs[order][np.searchsorted(cum, cum[-1] / 2)])
    dist = sorted(((abs(combined - math.log(s)), u, s) for u, s in UNITS))
    (d0, unit, scale), (d1, runner, _) = dist[0], dist[1]
    margin = d1 / max(d0, 1e-9)
    evidence = {
        "by": "skeleton",
        "measures": {k: {"length": round(v, 4), "typical_m": typical[k][0], "implied_scale": round(typical[k][0] / v, 6),
                         "used": k in use} for k, v in lengths.items()},
        "combined_scale": round(math.exp(combined), 6),
        "runner_up": runner,
        "margin": round(min(margin, 1e6), 2),
        "ambiguous": bool(margin < 1.5),
        "spread": round(float(math.exp(logs.max() - logs.min())), 3),
    }
    return unit, scale, evidence


def _rest_vector(rest: np.ndarray, to_v1: tuple[int, ...]) -> np.ndarray:
    """Up direction of a rest pose: hips -> head (or shoulder centre), else the longest extent
    signed towards where most joints lie from the root (arms, spine and head outnumber legs)."""
    for a, b in ((_HC, _HD), (_HC, _SC), (_HC, _SP)):
        ia, ib = to_v1[a], to_v1[b]
        if ia >= 0 and ib >= 0:
            d = rest[ib] - rest[ia]
            if np.linalg.norm(d) > 0:
                return d
    ext = np.ptp(rest, axis=0)
    k = int(np.argmax(ext))
    sign = 1.0 if np.median(rest[:, k] - rest[0, k]) >= 0 else -1.0
    v = np.zeros(3)
    v[k] = sign * ext[k]
    return v


def _axis_of(v: np.ndarray) -> int:
    """Signed 1-based axis of the largest component (+2 = +y, -3 = -z)."""
    k = int(np.argmax(np.abs(v)))
    return (k + 1) * (1 if v[k] >= 0 else -1)


def infer_up(pos: np.ndarray, to_v1: tuple[int, ...], rest: np.ndarray | None = None) -> tuple[str, dict]:
    """(up axis of the file: 'y', 'z', 'x', '-y', '-z' or '-x'; evidence)."""
    votes: dict[str, tuple[np.ndarray, float]] = {}
    ignored = {}
    if rest is not None and len(rest) >= 2:
        rv = _rest_vector(rest, to_v1)
        if not np.linalg.norm(rv) > 0:
            pass  # a rest pose with every joint in one place says nothing
        elif _axis_of(rv) in (2, 3):
            votes["rest_pose"] = (rv, 2.0)
        else:
            ignored["rest_pose"] = [round(float(x / np.linalg.norm(rv)), 3) for x in rv]
    for name, pairs in (("trunk", ((_HC, _SC), (_HC, _HD), (_HC, _SP))), ("legs", ((_AL, _HL), (_AR, _HR)))):
        vs = []
        for a, b in pairs:
            ia, ib = to_v1[a], to_v1[b]
            if ia >= 0 and ib >= 0:
                vs.append(np.median(pos[:, ib] - pos[:, ia], axis=0))
                if name == "trunk":
                    break
        if vs:
            votes[name] = (np.mean(vs, axis=0), 1.0)
    total = np.zeros(3)
    ev_votes = {}
    for name, (v, w) in votes.items():
        n = float(np.linalg.norm(v))
        if n > 0:
            total += w * v / n
            ev_votes[name] = {"direction": [round(float(x / n), 3) for x in v], "weight": w}
    n = float(np.linalg.norm(total))
    if n == 0:
        return "y", {"by": "nothing measurable: taken as y up", "votes": ev_votes}
    k = _axis_of(total)
    share = abs(total[abs(k) - 1]) / n
    axis = ("-" if k < 0 else "") + "xyz"[abs(k) - 1]
    ev = {"by": "skeleton", "votes": ev_votes, "dominance": round(float(share), 3)}
    if ignored:
        ev["ignored"] = {k: {"direction": v, "why": "a rest pose along neither +y nor +z is no standing pose"} for k, v in ignored.items()}
    if share < UP_DOMINANCE:
        ev["by"] = f"unclear (the body's axis is {math.degrees(math.acos(min(1.0, share))):.0f}° off every axis): taken as y up"
        return "y", ev
    return axis, ev


def to_y_up(pos: np.ndarray, up: str) -> np.ndarray:
    """Rotate positions (..., 3) whose up axis is ``up`` so that up becomes +y (a proper rotation:
    handedness and left/right are kept)."""
    x, y, z = pos[..., 0], pos[..., 1], pos[..., 2]
    out = {
        "y": (x, y, z),
        "z": (x, z, -y),    # -90° about x
        "-z": (x, -z, y),   # +90° about x
        "x": (-y, x, z),    # +90° about z
        "-x": (y, -x, z),   # -90° about z
        "-y": (x, -y, -z),  # 180° about x
    }[up]
    return np.stack(out, axis=-1)


def height(pos_y_up: np.ndarray) -> float:
    """Median over frames of the figure's joint extent along y (metres once scaled)."""
    return float(np.median(np.ptp(pos_y_up[..., 1], axis=-1)))


def fix_hint(option: str, example: str) -> str:
    """Where a reader option is set, for messages: CLI, API and editor."""
    return (f"set {option} (command line: --read {option}={example}; API: POST /motions?{option}={example}; "
            f"editor: the upload options)")


def reading_summary(meta: dict) -> dict:
    """The decisions of a reader, from a motion's ``meta``, short enough to show a user:
    format, unit (and how it was decided), up axis (and how), height, body, any warning."""
    keys = ("format", "unit", "unit_scale", "up_axis", "height_m", "time_unit", "body_index", "body_id")
    out = {k: meta[k] for k in keys if k in meta}
    for k, src in (("unit_by", "unit_inference"), ("up_by", "up_inference"), ("time_by", "time_inference")):
        ev = meta.get(src)
        if isinstance(ev, dict) and "by" in ev:
            out[k] = ev["by"]
    warning = (meta.get("unit_inference") or {}).get("warning")
    if warning:
        out["warning"] = warning
    if isinstance(meta.get("bodies"), dict):
        out["bodies"] = len(meta["bodies"].get("bodies", []))
    return out
