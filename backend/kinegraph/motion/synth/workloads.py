"""Generated workloads: the reference benchmark "paper-4" and the out-of-the-box demo.

Both are made, never committed as files: skeletons from ``synthetic.synthetic_motion``, clouds
rendered by the Kinect-like actor (``actor.render_motion``), and a share of the "sensor"
skeletons corrupted the way Kinect gets them wrong (``corruption.corrupt_skeletons``) while the
clouds show the true body.  The true skeleton of each corrupted frame is kept in
``meta["corruption"]`` (``corruption.true_joints_from_meta`` rebuilds the whole true skeleton).

Generating paper-4 takes about a minute, so it is cached as native ``.npz`` files
(``io.save_npz``) under ``cache_dir`` (default ``$KINEGRAPH_CACHE`` or ``~/.cache/kinegraph``),
in a folder keyed by the parameters and by the source of the generating modules, so a change
of the actor or of the synthetic skeletons makes a new cache instead of reusing a stale one.
The cache's files are handled by ``io.workload_cache``, as is finding the real takes.
"""

from __future__ import annotations

import hashlib
import inspect
import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from kinegraph.motion import camera
from kinegraph.motion.synth import actor, actor_raycast, body, corruption, synthetic
from kinegraph.motion.synth.actor import render_motion
from kinegraph.motion.synth.corruption import corrupt_skeletons
from kinegraph.motion.camera import DepthCamera
from kinegraph.motion.io.workload_cache import (
    atomic_write,
    cache_folder,
    cached_motions,
    datasets_dir,
    mark_complete,
    missing_motion_files,
    open_mapped_motions,
    real_take_files,
)
from kinegraph.motion.types import Motion


@dataclass(frozen=True)
class Paper4Spec:
    """The reference workload of DESIGN.md section 6."""

    kinds: tuple[str, ...] = ("arm raise", "wave", "side bend", "march in place")  # four different exercises; each keeps the whole body in view
    periods_s: tuple[float, ...] = (2.5, 1.0, 3.0, 1.2)  # seconds per repetition of each exercise
    idle_s: float = 1.5  # standing still before and after the activity, seconds
    fps: float = 30.0  # frames per second
    corrupt_share: float = 0.1  # share of sensor skeletons corrupted (the paper: about 10 % suspect frames)
    corrupt_run_frames: tuple[int, int] = (1, 6)  # a corruption lasts 1-6 consecutive frames, as Kinect errors do
    camera_mode: str = "640x480"  # Kinect v1 depth mode the clouds are rendered in


def _code_digest() -> str:
    h = hashlib.sha256()
    for mod in (actor, body, corruption, actor_raycast, camera, synthetic):
        h.update(inspect.getsource(mod).encode())
    h.update(inspect.getsource(Paper4Spec).encode())
    return h.hexdigest()[:12]


def _reps(frames: int, fps: float, idle_s: float, period_s: float) -> int:
    active_s = frames / fps - 2 * idle_s
    reps = int(active_s // period_s)
    if reps < 1:
        raise ValueError(f"{frames} frames at {fps} fps leave no room for one {period_s} s repetition between "
                         f"{idle_s} s idle phases; use at least {int((2 * idle_s + period_s) * fps) + 1} frames")
    return reps


def _generate(
    specs: list[tuple[str, int, float, int]],
    *,
    frames: int | None,
    points_per_frame: int | None,
    corrupt_share: float,
    corrupt_run_frames: tuple[int, int],
    cam: DepthCamera,
    idle_s: float,
    fps: float,
    progress: Callable[[int, int], None] | None,
) -> list[Motion]:
    out = []
    total = len(specs)
    for i, (kind, reps, period, s) in enumerate(specs):
        m = synthetic.synthetic_motion(kind, frames=frames, reps=reps, period_s=period, idle_s=idle_s, fps=fps, seed=s)
        m = render_motion(m, camera=cam, points_per_frame=points_per_frame, seed=s)
        if corrupt_share > 0:
            m, _, _ = corrupt_skeletons(m, corrupt_share, seed=s, run_frames=corrupt_run_frames)
        out.append(m)
        if progress is not None:
            progress(i + 1, total)
    return out


def paper4(
    *,
    seed: int = 0,
    points_per_frame: int = 20_000,
    frames: int = 900,
    cache_dir: str | os.PathLike | None = None,
    cache: bool = True,
    spec: Paper4Spec | None = None,
    progress: Callable[[int, int], None] | None = None,
    mapped: bool = False,
) -> list[Motion]:
    """The "paper-4" reference workload: four motions x 900 frames x 20,000 points, 20 joints.

    Parameters
    ----------
    seed : int
        The same seed gives the same workload.
    points_per_frame : int
        Cloud points per frame (at most: the actor keeps what a 640x480 Kinect v1 sees, about
        23,000-24,000 points of a standing adult at 2.5 m).
    frames : int
        Frames per motion (30 s at 30 fps).
    cache_dir : path, optional
        Where to cache (default ``io.workload_cache.default_cache_dir()``).
    cache : bool
        False: always generate, write nothing.
    spec : Paper4Spec, optional
    progress : callable(done, total), optional
        Called after each motion is generated (not when read from the cache).
    mapped : bool
        Return the motions with their clouds mapped from the cache files (``streamed.py``);
        needs ``cache``.

    Returns
    -------
    list of 4 Motion
        Kinect v1 skeletons with 10 % of valid frames corrupted in runs of 1-6 frames
        (``meta["corruption"]``),
        clouds of the true body (``meta["actor"]``), ``intrinsics`` of the Kinect camera.
    """
    spec = spec or Paper4Spec()
    if len(spec.kinds) != len(spec.periods_s):
        raise ValueError("Paper4Spec needs one period per kind")
    if not (isinstance(frames, int) and frames >= 1):
        raise ValueError(f"frames must be a positive integer, got {frames!r}")
    specs = [(k, _reps(frames, spec.fps, spec.idle_s, p), p, seed * 1000 + i)
             for i, (k, p) in enumerate(zip(spec.kinds, spec.periods_s))]
    cam = DepthCamera.kinect_v1(spec.camera_mode)

    def make() -> list[Motion]:
        ms = _generate(specs, frames=frames, points_per_frame=points_per_frame,
                       corrupt_share=spec.corrupt_share, corrupt_run_frames=spec.corrupt_run_frames,
                       cam=cam, idle_s=spec.idle_s, fps=spec.fps, progress=progress)
        return [m.replace(meta={**m.meta, "workload": "paper-4"}) for m in ms]

    if not cache:
        return make()
    key = {"workload": "paper-4", "seed": seed, "points_per_frame": points_per_frame, "frames": frames,
           "spec": repr(spec)}
    return cached_motions(key, _code_digest(), cache_dir, make, "paper4", mapped=mapped)


def demo_motions_with_clouds(
    seed: int = 0,
    points_per_frame: int = 5_000,
    *,
    corrupt_share: float = 0.1,
    corrupt_run_frames: tuple[int, int] = (1, 6),
    cache_dir: str | os.PathLike | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[Motion]:
    """The product's out-of-the-box demo: ``synthetic.demo_motions`` with Kinect-like clouds.

    Four exercises of 12-13 s at 30 fps, clouds of ``points_per_frame`` points rendered at
    640x480, and ``corrupt_share`` of the sensor skeletons corrupted (in runs of
    ``corrupt_run_frames`` consecutive frames) so that the repair step has something to repair.
    Cached like ``paper4`` only when ``cache_dir`` is given.
    """
    cam = DepthCamera.kinect_v1()

    def make() -> list[Motion]:
        out = []
        base = synthetic.demo_motions(seed)
        for i, m in enumerate(base):
            s = seed * 1000 + i
            r = render_motion(m, camera=cam, points_per_frame=points_per_frame, seed=s)
            if corrupt_share > 0:
                r, _, _ = corrupt_skeletons(r, corrupt_share, seed=s, run_frames=corrupt_run_frames)
            out.append(r.replace(meta={**r.meta, "workload": "demo"}))
            if progress is not None:
                progress(i + 1, len(base))
        return out

    if cache_dir is None:
        return make()
    key = {"workload": "demo", "seed": seed, "points_per_frame": points_per_frame, "corrupt_share": corrupt_share,
           "corrupt_run_frames": list(corrupt_run_frames)}
    return cached_motions(key, _code_digest(), cache_dir, make, "demo")


# ---------------------------------------------------------------------------- session-20
@dataclass(frozen=True)
class Session20Spec:
    """The "session-20" workload of issue 16: twenty exercises of one minute with clouds."""

    motions: int = 20  # exercises in the session
    frames: int = 1_800  # frames per motion (60 s at 30 fps)
    fps: float = 30.0
    noise_m: float = 0.005  # Gaussian joint noise added per repeat of a take, metres
    distance_m: float = 2.5  # the take is staged this far before the sensor, as paper-4's figure stands
    corrupt_share: float = 0.1
    corrupt_run_frames: tuple[int, int] = (1, 6)
    camera_mode: str = "640x480"


def _session_take(path: str, index: int, spec: Session20Spec) -> Motion:
    """Motion ``index`` of session-20: one real take played forward and back (no jump at the
    turns) with fresh joint noise per repeat until ``spec.frames`` frames, staged before the camera."""
    import numpy as np

    from kinegraph.motion.synth.actor import stage_before_camera
    from kinegraph.motion.io import load_motions

    take = load_motions(path)[0]
    j = take.joints[take.valid]
    rng = np.random.default_rng(index)
    parts, n, forward = [], 0, True
    while n < spec.frames:
        part = j if forward else j[::-1]
        parts.append(part + rng.normal(0, spec.noise_m, size=part.shape).astype(np.float32))
        n += len(part)
        forward = not forward
    joints = np.concatenate(parts)[: spec.frames]
    m = Motion.from_joints(joints, spec.fps, name=take.name, source=Path(path).name)
    return stage_before_camera(m, distance_m=spec.distance_m)


def _make_session_motion(args: tuple) -> str:
    """Generate one motion of session-20 and write it to ``out`` (run in a worker process)."""
    path, index, spec, points_per_frame, seed, out = args
    from kinegraph.motion.io import save_npz

    s = seed * 1000 + index
    m = _session_take(path, index, spec)
    m = render_motion(m, camera=DepthCamera.kinect_v1(spec.camera_mode), points_per_frame=points_per_frame, seed=s)
    if spec.corrupt_share > 0:
        m, _, _ = corrupt_skeletons(m, spec.corrupt_share, seed=s, run_frames=spec.corrupt_run_frames)
    m = m.replace(meta={**m.meta, "workload": "session-20"})
    atomic_write(Path(out), lambda tmp: save_npz(m, tmp))
    return out


def session20(
    *,
    seed: int = 0,
    points_per_frame: int = 20_000,
    frames: int | None = None,
    motions: int | None = None,
    cache_dir: str | os.PathLike | None = None,
    workers: int | None = None,
    spec: Session20Spec | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[Motion]:
    """The "session-20" workload: twenty motions x 1,800 frames x 20,000 points, 20 joints.

    Each motion is one real take of ``real_take_files()`` (Kinder-Gator's exercises of two
    people, then MSRC-12), repeated forward and back with 5 mm of joint noise per repeat to
    ``frames`` frames, staged 2.5 m before a 640x480 Kinect v1 and rendered by the synthetic
    actor; 10 % of the sensor skeletons are corrupted as in paper-4. About 10 GB of clouds: it
    is always written to the cache (one ``.npz`` per motion, generated in ``workers``
    processes, each written as soon as it is made, so an interrupted run resumes) and returned
    **mapped** (``io.npz.open_npz_mapped``): the skeletons in memory, the clouds in the files.

    Raises
    ------
    FileNotFoundError
        Without the real takes (``$KINEGRAPH_DATASETS``).
    """
    from concurrent.futures import ProcessPoolExecutor

    spec = spec or Session20Spec()
    if frames is not None or motions is not None:
        spec = Session20Spec(**{**spec.__dict__, **({"frames": frames} if frames else {}), **({"motions": motions} if motions else {})})
    files = real_take_files()
    if len(files) < spec.motions:
        raise FileNotFoundError(f"session-20 needs {spec.motions} real takes under {datasets_dir()}/kinect_v1, found {len(files)}; "
                                "set KINEGRAPH_DATASETS")
    files = files[: spec.motions]
    key = {"workload": "session-20", "seed": seed, "points_per_frame": points_per_frame, "spec": repr(spec),
           "takes": [f.name for f in files]}
    h = hashlib.sha256(inspect.getsource(_session_take).encode())
    digest = hashlib.sha256(json.dumps({**key, "code": _code_digest(), "take": h.hexdigest()}, sort_keys=True).encode()).hexdigest()[:16]
    folder = cache_folder(cache_dir, f"session20-{digest}")
    todo = [(str(files[i]), i, spec, points_per_frame, seed, str(path)) for i, path in missing_motion_files(folder, spec.motions)]
    done = spec.motions - len(todo)
    if todo:
        n = max(1, min(workers or os.cpu_count() or 1, len(todo)))
        with ProcessPoolExecutor(n) as pool:
            for _ in pool.map(_make_session_motion, todo):
                done += 1
                if progress is not None:
                    progress(done, spec.motions)
        mark_complete(folder, key, spec.motions)
    return open_mapped_motions(folder, spec.motions)
