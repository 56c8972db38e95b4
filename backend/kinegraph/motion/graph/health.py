"""Graph health: which motion reaches which, dead ends, unreachable motions, bridges (DESIGN.md 4).

Reachability follows the playback model (``playback.py``, docs/graph-json.md "Playback"): motion a
reaches motion b when a request for b made at some moment of a's idle playing has a finite wait,
the same rule the switch latency and the player use. A transition is *unusable* when no way into
its source (a pass of the loop, the end of a transition into it, the start) can wait for it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from kinegraph.motion.graph.loops import Loop
from kinegraph.motion.graph.playback import PlaybackModel
from kinegraph.motion.graph.transitions import Transition

__all__ = ["Health", "graph_health"]


@dataclass(frozen=True)
class Health:
    """Health of a motion graph.

    Attributes
    ----------
    reach : ndarray of shape (M, M), bool
        ``reach[a, b]``: a request for b made while a plays can be answered.
    reachability : float
        Share of ordered pairs (a != b) with ``reach[a, b]``; 1.0 for a single motion.
    dead_ends : list of int
        Motions from which no other motion can be reached (a viewer there cannot switch away).
    unreachable : list of int
        Motions no other motion reaches.
    no_loop : list of int
        Motions without a loop (played through, then the player heads home).
    unusable : list of int
        Indices of transitions the player never takes.
    bridges : list of int
        Indices of synthesized transitions (``bridges.py``).
    warnings : list of str
        Readable sentences for the editor and the command line.
    messages : list of dict
        The same, one ``{"code", "params"}`` per warning, for the editor to show in the author's
        language (codes in ``kinegraph.messages.CODES``; motion ids as in ``ids``).
    """

    reach: np.ndarray
    reachability: float
    dead_ends: list[int] = field(default_factory=list)
    unreachable: list[int] = field(default_factory=list)
    no_loop: list[int] = field(default_factory=list)
    unusable: list[int] = field(default_factory=list)
    bridges: list[int] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    messages: list[dict] = field(default_factory=list)

    def to_json(self, ids: list[str]) -> dict:
        return {
            "reachability": round(self.reachability, 6),
            "reach": {ids[a]: [ids[b] for b in np.flatnonzero(self.reach[a]) if b != a] for a in range(len(ids))},
            "dead_ends": [ids[i] for i in self.dead_ends],
            "unreachable": [ids[i] for i in self.unreachable],
            "no_loop": [ids[i] for i in self.no_loop],
            "unusable_transitions": list(self.unusable),
            "bridges": list(self.bridges),
            "warnings": list(self.warnings),
            "messages": list(self.messages),
        }


def graph_health(ids: list[str], model: PlaybackModel, loops: list[Loop | None], transitions: list[Transition], *,
                 fps: float = 30.0, threshold_per_joint: float | None = None, joints_used: list[int] | None = None) -> Health:
    """Reachability, dead ends, unreachable motions, bridges and warnings.

    Parameters
    ----------
    ids : list of str, length M
        Motion ids used in warnings.
    model : PlaybackModel
        The graph's playback model (``playback.model_of``), built from ``loops`` and ``transitions``.
    loops : list of Loop or None, length M
    transitions : list of Transition
        In the model's order; ``synthesized`` ones are bridges.
    fps : float
        For durations in warnings.
    threshold_per_joint : float, optional
        The search's threshold, to say how far a bridge is above it.
    joints_used : list of int, optional
        Joints compared per transition (for the cost per joint in warnings; default 20).
    """
    M = len(ids)
    warnings: list[str] = []
    messages: list[dict] = []

    def coded(code: str, **params) -> None:
        messages.append({"code": code, "params": params})
    unusable_idx = [k for k in range(len(transitions)) if not model.usable(k)]
    for k in unusable_idx:
        t = transitions[k]
        warnings.append(f"transition {ids[t.source]} -> {ids[t.target]} (frame {t.from_frame} -> {t.to_frame}) can never be "
                        f"taken: no way into {ids[t.source]} passes frame {t.from_frame} before it")
        coded("health.unusable_transition", source=ids[t.source], target=ids[t.target], from_frame=int(t.from_frame),
              to_frame=int(t.to_frame))
    for t in transitions:
        lt = loops[t.target]
        if lt is not None and t.to_frame > lt.end and t.source != t.target:  # a skip lands on toward the exits
            warnings.append(
                f"transition {ids[t.source]} -> {ids[t.target]} lands at frame {t.to_frame}, after {ids[t.target]}'s loop "
                f"end {lt.end}: the player plays on and cuts back to the loop start"
            )
            coded("health.lands_after_loop", source=ids[t.source], target=ids[t.target], to_frame=int(t.to_frame),
                  loop_end=int(lt.end))
    bridges = [k for k, t in enumerate(transitions) if t.synthesized]
    for k in bridges:
        t = transitions[k]
        J = joints_used[k] if joints_used is not None else 20
        per = t.cost / max(J, 1)
        above = f", {per / threshold_per_joint:.1f} x the threshold" if threshold_per_joint else ""
        n = t.n or 0
        why = "shorten switch waits" if t.purpose == "shortcut" else "connect the graph"
        warnings.append(f"bridge {ids[t.source]} -> {ids[t.target]} (frame {t.from_frame} -> {t.to_frame}) was synthesized to "
                        f"{why}: cost {per:.3f} m per joint{above}, blended over {2 * n / fps:.2f} s")
        coded("health.bridge_shortcut" if t.purpose == "shortcut" else "health.bridge_join", source=ids[t.source],
              target=ids[t.target], from_frame=int(t.from_frame), to_frame=int(t.to_frame),
              cost_per_joint=round(float(per), 4),
              threshold_ratio=round(float(per / threshold_per_joint), 2) if threshold_per_joint else None,
              blend_s=round(2 * n / fps, 3))
    reach = model.reach()
    off = ~np.eye(M, dtype=bool)
    share = float(reach[off].mean()) if M > 1 else 1.0
    no_loop = [i for i in range(M) if loops[i] is None]
    for i in no_loop:
        warnings.append(f"{ids[i]} has no loop: it plays through once, then the player heads back to a motion with a loop")
        coded("health.no_loop", motion=ids[i])
    dead, unreach = [], []
    if M > 1:
        for i in range(M):
            if not reach[i][off[i]].any():
                dead.append(i)
                warnings.append(f"{ids[i]} is a dead end: no other motion can be reached from it, so a viewer who reaches it cannot switch away")
                coded("health.dead_end", motion=ids[i])
            if not reach[:, i][off[:, i]].any():
                unreach.append(i)
                warnings.append(f"{ids[i]} is unreachable: no other motion leads to it")
                coded("health.unreachable", motion=ids[i])
        missing = [(a, b) for a in range(M) for b in range(M) if a != b and not reach[a, b]]
        if missing and len(missing) <= 10:
            warnings.append("no way from " + ", ".join(f"{ids[a]} to {ids[b]}" for a, b in missing))
            coded("health.no_way", pairs=[[ids[a], ids[b]] for a, b in missing])
        elif missing:
            warnings.append(f"{len(missing)} of {M * (M - 1)} ordered motion pairs have no way between them")
            coded("health.pairs_missing", missing=len(missing), pairs=M * (M - 1))
    return Health(reach, share, dead, unreach, no_loop, unusable_idx, bridges, warnings, messages)
