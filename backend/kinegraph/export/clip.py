"""What an export shows: a clip of frames taken from a built graph.

A ``Clip`` is a list of shown frames, each a captured frame of a motion or a spliced frame of an
edge (a loop or a transition), with the 4x4 placement that puts it in the clip's coordinates.
Clips come from

- ``motion_clip``: a motion as stored, frames 0 .. F-1;
- ``loop_clip``: one pass of a motion's loop as the player shows it (captured ``start + n ..
  end - n``, then the 2n spliced frames of the junction back to the start), so it repeats
  seamlessly;
- ``transition_clip``: a transition's 2n spliced frames, all in the source motion's coordinates
  (the target's are mapped back with the floor alignment);
- ``route_clip``: a tour through motions as the graph's player (``motion.graph.player.Player``)
  shows it: a pass of the first motion's loop, then, for each next motion, the request for it,
  the frames until the player stands at the end of the transition into it and a pass of its
  loop. Floor alignments accumulate as in the viewer.

Frames are read from the result's prepared motions (Kinect v1 layout, the graph's fps), its
splices and, where present, its captured and deformed clouds.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from kinegraph.motion.graph.player import Player

#: a route step limit per leg (frames): a route the player cannot finish in this many is refused
MAX_LEG_STEPS = 100_000


@dataclass
class Clip:
    """Shown frames of a result.

    Attributes
    ----------
    name : str
    frames : list of (int, int, int, int)
        Per shown frame (motion, frame, splice, k): a captured frame (splice = -1) or spliced
        frame k of ``result.splices()[splice]``; ``motion`` is whose coordinates it is in.
    world : ndarray of shape (len(frames), 4, 4)
        Row-major placement of each frame in the clip's coordinates.
    """

    name: str
    frames: list[tuple[int, int, int, int]]
    world: np.ndarray
    notes: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.frames)


def _splice_index(result) -> tuple[dict[int, int], dict[int, int]]:
    """(loop splice index by motion, transition splice index by transition) into ``splices()``."""
    loops, k = {}, 0
    for i, s in enumerate(result.loop_splices):
        if s is not None:
            loops[i] = k
            k += 1
    return loops, {t: k + t for t in range(len(result.transition_splices))}


def _matrix(al) -> np.ndarray:
    return np.eye(4) if al is None else np.asarray(al.matrix, np.float64)


def motion_clip(result, motion_id: str) -> Clip:
    """Motion ``motion_id`` as stored (every captured frame)."""
    i = result.index(motion_id)
    F = result.motions[i].n_frames
    return Clip(f"motion_{motion_id}", [(i, f, -1, 0) for f in range(F)], np.broadcast_to(np.eye(4), (F, 4, 4)).copy())


def loop_clip(result, motion_id: str) -> Clip | None:
    """One pass of motion ``motion_id``'s loop as played (None when it has no loop)."""
    i = result.index(motion_id)
    lp, sp = result.loops[i], result.loop_splices[i]
    if lp is None:
        return None
    loops, _ = _splice_index(result)
    n = int(sp.n) if sp is not None else 0
    frames = [(i, f, -1, 0) for f in range(lp.start + n, lp.end - n + 1)]
    if sp is not None:
        frames += [(i, -1, loops[i], k) for k in range(2 * n)]
    return Clip(f"loop_{motion_id}", frames, np.broadcast_to(np.eye(4), (len(frames), 4, 4)).copy(),
                {"first_frame": lp.start + n})


def transition_clip(result, index: int) -> Clip:
    """The spliced frames of transition ``index``, in its source motion's coordinates."""
    t = result.transitions[index]
    sp = result.transition_splices[index]
    _, trs = _splice_index(result)
    n = int(sp.n)
    A = _matrix(t.alignment)
    frames, world = [], []
    for k in range(2 * n):
        frames.append((t.source if k < n else t.target, -1, trs[index], k))
        world.append(np.eye(4) if k < n else A)
    name = f"transition_{index}_{result.ids[t.source]}_to_{result.ids[t.target]}"
    return Clip(name, frames, np.asarray(world).reshape(-1, 4, 4))


def _pass_length(model, m: int) -> int:
    lp = model.loops[m]
    if lp is not None:
        return lp.p - lp.q1 + 1
    return model.hi[m] - model.lo[m] + 1


def route_clip(result, motion_ids: Sequence[str], passes: int = 1) -> Clip:
    """A tour through ``motion_ids`` as the player shows it; ``ValueError`` for an empty route,
    an unknown id or a motion the graph cannot reach from the one before it."""
    ids = [str(m).strip() for m in motion_ids]
    if not ids or any(not m for m in ids):
        raise ValueError("the route is empty; give motion ids, e.g. --route m1,m2")
    idx = [result.index(m) for m in ids]
    model = result.playback_model()
    loops, trs = _splice_index(result)
    player = Player(model)
    player.reset(idx[0])
    frames, world = [], []

    def record() -> None:
        m, f, e, k = player.shown()
        if e == -1 or f >= 0:  # a captured frame (an unspliced edge shows its target's frame)
            frames.append((m, f, -1, 0))
        elif e >= 0:
            t = result.transitions[e]
            frames.append((t.source if k < int(result.transition_splices[e].n) else t.target, -1, trs[e], k))
        else:
            mm = -(e + 2)
            frames.append((mm, -1, loops[mm], k))
        world.append(player.world.copy())

    # the first frame: where the player stands
    frames.append((idx[0], player.frame, -1, 0))
    world.append(player.world.copy())
    for _ in range(passes * _pass_length(model, idx[0]) - 1):
        player.step()
        record()
    for a, b in zip(idx, idx[1:]):
        if a == b:
            continue
        if player.request(b) is None:
            raise ValueError(f"motion {result.ids[b]!r} cannot be reached from {result.ids[a]!r} in this graph; "
                             "see its health report, or leave it out of the route")
        before = len(player.events)
        steps = 0
        while len(player.events) == before:
            player.step()
            record()
            steps += 1
            if steps > MAX_LEG_STEPS:
                raise ValueError(f"the player did not reach {result.ids[b]!r} from {result.ids[a]!r} within "
                                 f"{MAX_LEG_STEPS} frames")
        for _ in range(passes * _pass_length(model, b)):
            player.step()
            record()
    return Clip("route_" + "_".join(ids), frames, np.asarray(world).reshape(-1, 4, 4), {"route": ids})


def tour_ids(result) -> list[str]:
    """Every motion in graph order (the default route of video exports)."""
    return list(result.ids)


def clip_joints(result, clip: Clip) -> tuple[np.ndarray, np.ndarray]:
    """Joint positions (F, 20, 3) of a clip's frames in its coordinates, and which frames have a
    skeleton (F,) bool."""
    sps = result.splices()
    out = np.zeros((len(clip), 20, 3), np.float64)
    ok = np.ones(len(clip), bool)
    for r, (m, f, s, k) in enumerate(clip.frames):
        if s < 0:
            x = result.motions[m].joints[f]
            ok[r] = bool(result.motions[m].valid[f])
        else:
            x = sps[s].joints[k]
        W = clip.world[r]
        out[r] = x @ W[:3, :3].T + W[:3, 3]
    return out, ok


def clip_present(result, clip: Clip) -> np.ndarray:
    """Kinect v1 joints (20,) present in every motion the clip shows."""
    ms = sorted({m for m, _, _, _ in clip.frames})
    return np.logical_and.reduce([result.joint_masks[m] for m in ms]) if ms else np.ones(20, bool)


def has_clouds(result, clip: Clip) -> bool:
    """True when every frame of the clip has a cloud (captured or deformed)."""
    sc = result.spliced_clouds
    for m, f, s, _ in clip.frames:
        if s < 0 and result.motions[m].points is None:
            return False
        if s >= 0 and (not sc or sc[s] is None):
            return False
    return True


def frame_cloud(result, clip: Clip, r: int) -> tuple[np.ndarray, np.ndarray | None]:
    """Cloud (P, 3) float32 of shown frame r in the clip's coordinates, and its colours or None."""
    m, f, s, k = clip.frames[r]
    if s < 0:
        mo = result.motions[m]
        pts, col = mo.cloud(f), mo.cloud_colors(f)
    else:
        c = result.spliced_clouds[s]
        pts = c.cloud(k)
        col = c.colors[c.offsets[k]: c.offsets[k + 1]] if c.colors is not None else None
    W = clip.world[r]
    if not np.allclose(W, np.eye(4)):
        pts = (pts.astype(np.float64) @ W[:3, :3].T + W[:3, 3]).astype(np.float32)
    return pts, col


def with_captured_clouds(result, stored) -> tuple[object, list[str]]:
    """The result with the captured clouds of the motions it was built from put back (a saved
    graph holds only the deformed clouds of spliced frames), and why any were not
    (``GraphResult.with_captured_clouds``: frame by frame, also where the build resampled).
    """
    return result.with_captured_clouds(stored)
