"""The result type of a build, ``GraphResult``: what ``pipeline.build_graph`` returns and
``edits.apply_edits`` corrects.

``to_json()`` is graph.json (docs/graph-json.md), ``save(dir)`` / ``load(dir)`` write and read the
stored result (graph.json and one arrays file, ``kinegraph.motion.io.result_store``, which alone
knows the files), ``with_captured_clouds`` puts the captured clouds of the motions back on a loaded
result (a stored result keeps only the deformed clouds of its spliced frames).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Sequence

import numpy as np

from kinegraph.motion.clouds.deform_splices import SplicedClouds
from kinegraph.motion.clouds.fitting import RepairReport
from kinegraph.motion.graph.health import Health, graph_health
from kinegraph.motion.graph.loops import Loop
from kinegraph.motion.graph.playback import PlaybackModel, model_of
from kinegraph.motion.graph.splice import Splice
from kinegraph.motion.graph.transitions import Transition
from kinegraph.motion.io.result_store import read_result, result_document, save_result
from kinegraph.motion.params import GraphParams
from kinegraph.motion.resample import frames_cloud, nearest_frames
from kinegraph.motion.types import Motion

__all__ = ["GraphResult", "result_health"]


@dataclass(frozen=True, eq=False)
class GraphResult:
    """A built motion graph.

    Attributes
    ----------
    motions : tuple of Motion
        The prepared motions (Kinect v1 layout, ``params.fps``); frame numbers index these.
    ids : tuple of str
        Motion ids ("m1", ... or the ids given).
    loops : tuple of (Loop or None)
        One per motion.
    transitions : tuple of Transition
    loop_splices : tuple of (Splice or None)
        The splice of each motion's loop junction (end -> start).
    transition_splices : tuple of Splice
        One per transition.
    loop_quality, transition_quality : tuple of dict
        Per-edge figures: ``seam_jerk_before``, ``seam_jerk_after``.
    quality : dict
        Graph figures: accel reference, seam jerk summary, latency per pair, reachability.
    health : Health
    params : GraphParams
    joint_masks : ndarray of shape (M, 20), bool
        Kinect v1 joints present in each motion.
    candidates : tuple of ndarray of shape (F_i,), bool
        Frames allowed as loop/transition ends.
    analysis : tuple of dict
        Per motion: active part, period, active level, loop search notes.
    timings : dict
        Seconds per stage.
    repair : RepairReport or None
        Cloud/skeleton repair of the motions with clouds (None: no motion has a cloud).
    spliced_clouds : tuple of (SplicedClouds or None)
        Deformed clouds of each splice, aligned with ``splices()``; empty without clouds.
    source_frames : tuple of (ndarray of shape (F_i,), int64, or None)
        Per motion, the frame of the motion given to the build whose cloud each prepared frame
        shows (the nearest one when it was resampled); None where no resampling happened. Empty
        for results stored before this was kept.
    """

    motions: tuple[Motion, ...]
    ids: tuple[str, ...]
    loops: tuple[Loop | None, ...]
    transitions: tuple[Transition, ...]
    loop_splices: tuple[Splice | None, ...]
    transition_splices: tuple[Splice, ...]
    loop_quality: tuple[dict | None, ...]
    transition_quality: tuple[dict, ...]
    quality: dict
    health: Health
    params: GraphParams
    joint_masks: np.ndarray
    candidates: tuple[np.ndarray, ...]
    analysis: tuple[dict, ...] = ()
    timings: dict = field(default_factory=dict)
    repair: RepairReport | None = None
    spliced_clouds: tuple[SplicedClouds | None, ...] = ()
    source_frames: tuple[np.ndarray | None, ...] = ()

    # ------------------------------------------------------------------ lookups
    def index(self, motion_id: str) -> int:
        """Index of a motion id; ``ValueError`` listing the ids when unknown."""
        try:
            return self.ids.index(motion_id)
        except ValueError:
            raise ValueError(f"unknown motion id {motion_id!r}; the graph has {list(self.ids)}") from None

    def splices(self) -> list[Splice]:
        """All splices in graph.json order: loops (by motion), then transitions."""
        return [s for s in self.loop_splices if s is not None] + list(self.transition_splices)

    def playback_model(self) -> PlaybackModel:
        """The graph's playback model (``playback.py``)."""
        return model_of([m.n_frames for m in self.motions], self.loops, self.transitions, self.params.splice.n)

    # ------------------------------------------------------------------ graph.json and files
    def to_json(self) -> dict:
        """graph.json as a dict (format "kinegraph.graph/2"; see docs/graph-json.md)."""
        return result_document(self)

    def save(self, directory: str | os.PathLike, *, compact: bool = False) -> Path:
        """Write graph.json and its arrays file into ``directory`` (created; ``io.result_store``),
        graph.json last and atomically; ``compact`` writes graph.json without spaces. Returns
        graph.json's path."""
        return save_result(self, directory, compact=compact)

    @classmethod
    def load(cls, directory: str | os.PathLike) -> "GraphResult":
        """Read a graph written by ``save`` (or by the earlier layout); ``ValueError`` when the
        files do not fit together. The motions have their skeletons, not their clouds
        (``with_captured_clouds``); the deformed clouds and the repair report come back."""
        f = read_result(directory)
        health = result_health(list(f["ids"]), [m.n_frames for m in f["motions"]], f["loops"], f["transitions"],
                               f["params"], f["joint_masks"])
        return cls(health=health, **f)

    def with_captured_clouds(self, stored: Sequence[Motion | None]) -> tuple["GraphResult", list[str]]:
        """The result with the captured clouds of the motions it was built from put back, and why
        any were not.

        ``stored`` holds the motions given to the build, in order (None: skip that one). A
        resampled motion's frames take the clouds of ``source_frames`` (recomputed from the
        captured motion for a result stored without them); a cloud is not put back where the frames
        do not match. ``ValueError`` when ``stored`` does not have one motion per graph motion.
        """
        motions, notes = list(self.motions), []
        if len(stored) != len(motions):
            raise ValueError(f"{len(stored)} stored motions for a graph of {len(motions)}; give the motions of the build, in order")
        for i, (m, orig) in enumerate(zip(motions, stored)):
            if orig is None or orig.points is None:
                continue
            src = self.source_frames[i] if self.source_frames else None
            if src is None and abs(orig.fps - m.fps) > 1e-6 * m.fps:
                src = nearest_frames(orig, m.fps)  # stored before source frames were kept: the build's own choice
            if src is None and orig.n_frames == m.n_frames:
                motions[i] = m.replace(points=orig.points, point_offsets=orig.point_offsets, colors=orig.colors)
            elif src is not None and len(src) == m.n_frames and (len(src) == 0 or 0 <= int(src.min()) <= int(src.max()) < orig.n_frames):
                motions[i] = m.replace(**frames_cloud(orig, np.asarray(src, np.int64)))
            else:
                notes.append(f"{orig.name}: {orig.n_frames} frames at {orig.fps:g} fps do not match motion {self.ids[i]} of the "
                             f"graph ({m.n_frames} at {m.fps:g}): its captured clouds cannot be matched frame by frame")
        return replace(self, motions=tuple(motions)), notes


def _joints_used(transitions: Sequence[Transition], masks: np.ndarray) -> list[int]:
    return [int(np.count_nonzero(masks[t.source] & masks[t.target])) for t in transitions]


def result_health(ids: list[str], n_frames: list[int], loops, transitions, params: GraphParams, masks: np.ndarray) -> Health:
    """The health of a graph (``graph.health``) under its playback model."""
    model = model_of(n_frames, loops, transitions, params.splice.n)
    return graph_health(ids, model, list(loops), list(transitions), fps=params.fps,
                        threshold_per_joint=params.transitions.max_cost_per_joint, joints_used=_joints_used(transitions, masks))
