"""The file cache of generated workloads (``synth.workloads``) and where the real takes they use are.

A cache entry is a folder ``<prefix>-<digest>`` under ``cache_dir`` (default
``default_cache_dir()``: ``$KINEGRAPH_CACHE`` or ``~/.cache/kinegraph``) holding one native
``.npz`` per motion (``m0.npz``, ``m1.npz``, ...) and ``complete.json`` once every motion is
written; each file is written beside and renamed (``atomic_write``), so an interrupted run
never leaves a half-written file in use. The digest is of the workload's key and of the code
that generates it (given by the caller), so a change of either makes a new entry.

The real Kinect v1 takes of the ``session-20`` workload are found under ``datasets_dir()``.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

from kinegraph.motion.io.npz import load_npz, open_npz_mapped, save_npz
from kinegraph.motion.types import Motion

__all__ = ["default_cache_dir", "atomic_write", "cached_motions", "cache_folder", "missing_motion_files",
           "mark_complete", "open_mapped_motions", "datasets_dir", "real_take_files"]


def default_cache_dir() -> Path:
    """``$KINEGRAPH_CACHE`` or ``~/.cache/kinegraph``."""
    env = os.environ.get("KINEGRAPH_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "kinegraph"


def atomic_write(path: Path, write: Callable[[str], None]) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".part")
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def cached_motions(key: dict, code: str, cache_dir: str | os.PathLike | None, make: Callable[[], list[Motion]],
                   prefix: str, mapped: bool = False) -> list[Motion]:
    """The motions of ``key`` (made by code whose digest is ``code``) from the cache, else made
    and cached. ``mapped``: returned with their clouds mapped from the cache files
    (``io.npz.open_npz_mapped``)."""
    read = open_npz_mapped if mapped else load_npz

    digest = hashlib.sha256(json.dumps({**key, "code": code}, sort_keys=True).encode()).hexdigest()[:16]
    folder = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    folder = folder / f"{prefix}-{digest}"
    done = folder / "complete.json"
    if done.is_file():
        try:
            n = json.loads(done.read_text())["motions"]
            return [read(folder / f"m{i}.npz") for i in range(n)]
        except (ValueError, KeyError, OSError):
            pass  # a damaged cache entry is regenerated (and rewritten) below
    motions = make()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        for i, m in enumerate(motions):
            # write beside, then rename: an interrupted run never leaves a half-written file in use
            atomic_write(folder / f"m{i}.npz", lambda tmp, m=m: save_npz(m, tmp))
        atomic_write(done, lambda tmp: Path(tmp).write_text(json.dumps({**key, "motions": len(motions)}, sort_keys=True)))
    except OSError:
        return motions  # the cache is only a shortcut: an unwritable cache folder must not lose the result
    if mapped:
        n = len(motions)
        del motions
        return [read(folder / f"m{i}.npz") for i in range(n)]
    return motions


# ------------------------------------------------------- an entry written a motion at a time
def cache_folder(cache_dir: str | os.PathLike | None, name: str) -> Path:
    """The entry ``name`` under ``cache_dir`` (default ``default_cache_dir()``), made if missing."""
    folder = (Path(cache_dir) if cache_dir is not None else default_cache_dir()) / name
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def missing_motion_files(folder: Path, n: int) -> list[tuple[int, Path]]:
    """(index, path) of the motion files of ``n`` not yet in the entry: what is left to make."""
    return [(i, folder / f"m{i}.npz") for i in range(n) if not (folder / f"m{i}.npz").is_file()]


def mark_complete(folder: Path, key: dict, n: int) -> None:
    """Write the entry's ``complete.json``: its key and that it holds ``n`` motions."""
    (folder / "complete.json").write_text(json.dumps({**key, "motions": n}, sort_keys=True))


def open_mapped_motions(folder: Path, n: int) -> list[Motion]:
    """The entry's ``n`` motions, their clouds mapped from the files (``io.npz.open_npz_mapped``)."""
    return [open_npz_mapped(folder / f"m{i}.npz") for i in range(n)]


# ------------------------------------------------------- the real takes
def datasets_dir() -> Path:
    """``$KINEGRAPH_DATASETS`` or ``../shared/datasets`` beside the repository."""
    env = os.environ.get("KINEGRAPH_DATASETS")
    # backend/kinegraph/motion/io/workload_cache.py -> the repository is parents[4]
    return Path(env) if env else Path(__file__).resolve().parents[4].parent / "shared" / "datasets"


def real_take_files() -> list[Path]:
    """The real Kinect v1 skeleton takes at 30 fps: Kinder-Gator's exercises, then MSRC-12's."""
    root = datasets_dir() / "kinect_v1"
    return sorted((root / "kindergator").glob("POSE-*.csv")) + sorted((root / "msrc12").glob("*.csv"))
