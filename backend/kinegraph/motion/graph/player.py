"""A player that steps a motion graph frame by frame under the playback model's rules
(``playback.PlaybackModel``): it loops unless heading for a transition, takes the planned route
when a motion is asked for, and carries each edge's floor transform. The Python twin of
``viewer/src/graph-player.js``; the golden cases (``tests/golden/playback_cases.json``) hold the
two to the same answers, and ``export.clip`` renders tours with it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from kinegraph.motion.graph.playback import INF, Edge, PlaybackModel

__all__ = ["Player"]

_I4 = np.eye(4)


@dataclass
class _Shown:
    motion: int = -1  # motion of the captured frame shown, or of the edge's target inside an edge
    frame: int = -1  # captured frame shown (-1 inside an edge)
    edge: int = -1  # -1, or the edge shown: transition index, or -(motion + 2) for a loop
    k: int = 0  # spliced frame of that edge


class Player:
    """The /2 player, step by step (the reference for ``viewer/src/player.js``'s GraphPlayer).

    After ``step()`` read ``motion``, ``frame`` (-1 inside an edge), ``edge`` (transition index,
    ``-(m + 2)`` for motion m's loop, -1 none), ``k`` (spliced frame) and ``world`` (4x4
    row-major placement matrix).
    """

    def __init__(self, model: PlaybackModel, *, available=None) -> None:
        self.model = model
        self.available = available
        self.reset()

    def reset(self, motion: int | None = None, frame: int | None = None) -> None:
        md = self.model
        if motion is None:
            motion, frame = md.start
        elif frame is None:
            lp = md.loops[motion]
            frame = lp.q1 if lp is not None else md.lo[motion]
        self.motion, self.frame, self.edge, self.k = int(motion), int(frame), -1, 0
        self.standing: tuple[int, int] | None = (self.motion, self.frame)
        self._cur: Edge | None = None
        self.world = _I4.copy()
        self.target = -1  # motion a visitor asked for
        self.auto = -1  # the home a motion without a loop heads for
        self.planned = -1  # transition taken next
        self.last_looped = self.motion if md.has_loop(self.motion) else -1
        self.steps = 0
        self.events: list[tuple[str, int, int]] = []  # (kind, motion, step): "arrive" for visitors' requests
        self._idle_home()

    # ------------------------------------------------------------------ requests
    @property
    def heading(self) -> int:
        if self.standing is None and self.edge >= 0:
            return self.model.trans[self.edge].target
        return self.motion

    def _anchor(self) -> tuple[int, int, int]:
        if self.standing is not None:
            return self.standing[0], self.standing[1], 0
        e = self._cur
        return e.target, e.land, e.span - self.k

    def request(self, b: int) -> dict[str, Any] | None:
        """Ask for motion b; returns the plan (``PlaybackModel.plan``) or None when unreachable.
        A request for the motion being played cancels any target (returns a zero wait)."""
        if b == self.heading:
            self.target, self.auto, self.planned = -1, -1, -1
            self._idle_home()
            return {"transition": -1, "wait": 0.0, "first_wait": 0.0, "frame_wait": 0.0, "route": []}
        self.target, self.auto = b, -1
        return self._plan()

    def _plan(self) -> dict[str, Any] | None:
        goal = self.target if self.target >= 0 else self.auto
        self.planned = -1
        if goal < 0:
            return None
        m, f, r = self._anchor()
        p = self.model.plan(goal, m, f, r, self.available)
        if p is not None:
            self.planned = p["transition"]
        return p

    def _idle_home(self) -> None:
        """Standing in a motion without a loop and asked for nothing: plan the way home."""
        md = self.model
        if self.target >= 0 or self.auto >= 0 or self.standing is None or md.has_loop(self.standing[0]):
            return
        m, f = self.standing
        best, best_total = -1, INF
        if self.last_looped >= 0:
            p = md.plan(self.last_looped, m, f, 0, self.available)
            if p is not None:
                best = self.last_looped
        if best < 0:
            for b in range(md.M):
                if b == m or not md.has_loop(b):
                    continue
                p = md.plan(b, m, f, 0, self.available)
                if p is not None and p["frame_wait"] < best_total:
                    best, best_total = b, p["frame_wait"]
        if best >= 0:
            self.auto = best
            self._plan()

    # ------------------------------------------------------------------ stepping
    def step(self) -> "Player":
        md = self.model
        self.steps += 1
        if self.standing is None:  # inside an edge
            e = self._cur
            self.k += 1
            if self.k == e.n:
                self._align(e)
            if self.k == 2 * e.n - 1:
                self._stand_after(e)
            return self
        m, f = self.standing
        if self.target >= 0 and self.planned < 0:  # a plan may have become possible (availability)
            self._plan()
        u = self.planned
        t = md.trans[u] if u >= 0 else None
        lp = md.loops[m]
        if t is not None and t.source == m and t.entry == f + 1:
            self._take(t, u)
        elif lp is not None and lp.entry == f + 1 and not (t is not None and t.source == m and t.entry > f + 1):
            self._take(lp, -(m + 2))
        elif f + 1 <= md.hi[m]:
            self._show(m, f + 1)
        else:
            self._show(m, lp.q1 if lp is not None else md.lo[m])
            # rule 4 cut: back at lo a motion without a loop may now wait for an exit it had
            # passed (a landing after its only way home); without this the player cycled lo..hi
            # for ever although the latency and health figures had it leave
            self._idle_home()
        return self

    def _show(self, m: int, f: int) -> None:
        self.motion, self.frame, self.edge, self.k = m, f, -1, 0
        self.standing = (m, f)
        if self.model.has_loop(m):
            self.last_looped = m

    def _take(self, e: Edge, index: int) -> None:
        if index >= 0:
            self.planned = -1
        self._cur = e
        self.edge, self.k, self.frame = index, 0, -1
        self.motion = e.target
        self.standing = None
        if e.n == 0:
            self._align(e)
            self.frame = e.q1
            self._stand_after(e)
        elif 2 * e.n - 1 == 0:  # pragma: no cover - n >= 1 gives span >= 1
            self._stand_after(e)

    def _stand_after(self, e: Edge) -> None:
        self.standing = (e.target, e.land)
        if self.model.has_loop(e.target):
            self.last_looped = e.target
        if self.edge >= 0:  # the end of a transition (a skip too: the plan goes on from where it lands)
            if self.target == e.target and e.source != e.target:
                self.target = -1
                self.events.append(("arrive", e.target, self.steps))
            if self.auto == e.target and e.source != e.target:
                self.auto = -1
            if self.target >= 0 or self.auto >= 0:
                self._plan()
            else:
                self.planned = -1
                self._idle_home()

    def _align(self, e: Edge) -> None:
        if e.matrix is not None:
            self.world = self.world @ np.asarray(e.matrix, dtype=np.float64)

    def shown(self) -> tuple[int, int, int, int]:
        """(motion, frame, edge, k) of the frame shown last."""
        return (self.motion, self.frame, self.edge, self.k)
