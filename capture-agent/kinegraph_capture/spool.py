"""The local spool: every chunk is on disk, fsynced, before anything is sent.

Layout of one take (folder ``<spool>/<client_capture_id>/``)::

    manifest.json     name, fps, joint set, intrinsics, client_capture_id, last_seq, finished,
                      server state (capture id, motion id); replaced atomically
    chunks.log        append-only, one JSON line per chunk: {"seq", "sha256", "bytes", "frames"};
                      fsynced after each line — the log is the truth
    chunks/00000000.npz   the wire-format bytes of chunk 0, written to a temporary file,
                      fsynced and renamed before its log line is appended
    lock              held (flock) by the process recording the take

A crash can leave a temporary file, a chunk file without its log line, or a torn last log line;
:meth:`Take.repair` keeps the longest prefix of chunks that verify and moves the rest aside to
``damaged/``.
"""

from __future__ import annotations

import fcntl
import json
import os
import re
import threading
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

from .chunks import decode_chunk, sha256_hex

FORMAT = "kinegraph.spool/1"


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that a crash leaves either the old file or the new one.

    The temporary file's name is unique per call (process id and a random part): the recorder
    and the live uploader are two threads of one process writing the same manifest."""
    tmp = path.with_name(path.name + f".{os.getpid()}.{uuid.uuid4().hex[:12]}.tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


@dataclass(frozen=True)
class ChunkEntry:
    """One line of ``chunks.log``."""

    seq: int
    sha256: str
    bytes: int
    frames: int


class TakeLocked(RuntimeError):
    """Another process is recording this take."""


_MANIFEST_LOCKS: dict[str, threading.Lock] = {}
_MANIFEST_LOCKS_GUARD = threading.Lock()


def _manifest_lock(folder: Path) -> threading.Lock:
    """The one lock of a take's manifest within this process (threads of a recorder and an uploader)."""
    key = str(Path(folder).resolve())
    with _MANIFEST_LOCKS_GUARD:
        return _MANIFEST_LOCKS.setdefault(key, threading.Lock())


class Take:
    """One spooled take (see the module docstring for its files)."""

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)
        if not (self.folder / "manifest.json").is_file():
            raise FileNotFoundError(f"{self.folder} is not a spooled take (no manifest.json)")
        self._lock_fd: int | None = None
        self._log_fd: int | None = None

    # -- manifest ----------------------------------------------------------------------------
    @property
    def manifest(self) -> dict:
        return json.loads((self.folder / "manifest.json").read_text())

    def update_manifest(self, **fields) -> dict:
        """Replace fields of the manifest atomically; returns the new manifest. Read, update and
        write hold the take's manifest lock, so the recorder's and the live uploader's threads
        never lose each other's fields."""
        with _manifest_lock(self.folder):
            m = self.manifest
            m.update(fields)
            write_atomic(self.folder / "manifest.json", json.dumps(m, indent=1, sort_keys=True).encode())
            return m

    @property
    def id(self) -> str:
        return self.folder.name

    @property
    def name(self) -> str:
        return self.manifest["name"]

    # -- locking -------------------------------------------------------------------------------
    def lock(self) -> None:
        """Take the recorder's lock; raises TakeLocked when a live process holds it."""
        fd = os.open(self.folder / "lock", os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise TakeLocked(f"take {self.id} is being recorded by another process") from None
        self._lock_fd = fd

    def is_recording(self) -> bool:
        """Whether a live process holds the recorder's lock (a killed recorder releases it)."""
        if self._lock_fd is not None:
            return True
        path = self.folder / "lock"
        if not path.exists():
            return False
        fd = os.open(path, os.O_RDWR)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        finally:
            os.close(fd)
        return False

    def unlock(self) -> None:
        if self._log_fd is not None:
            os.close(self._log_fd)
            self._log_fd = None
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None

    # -- chunks --------------------------------------------------------------------------------
    def chunk_path(self, seq: int) -> Path:
        return self.folder / "chunks" / f"{seq:08d}.npz"

    def entries(self) -> list[ChunkEntry]:
        """The chunks of the log, in order; a torn or inconsistent tail is not returned."""
        path = self.folder / "chunks.log"
        if not path.exists():
            return []
        out: list[ChunkEntry] = []
        data = path.read_bytes()
        for line in data.split(b"\n")[:-1]:  # the part after the last newline is torn
            try:
                d = json.loads(line)
                e = ChunkEntry(int(d["seq"]), str(d["sha256"]), int(d["bytes"]), int(d["frames"]))
            except (ValueError, KeyError, TypeError):
                break
            if e.seq != len(out):
                break
            out.append(e)
        return out

    def read_chunk(self, seq: int) -> bytes:
        return self.chunk_path(seq).read_bytes()

    def append_chunk(self, data: bytes, frames: int) -> ChunkEntry:
        """Spool one chunk: file written atomically, then its log line appended and fsynced."""
        seq = self.manifest["last_seq"] + 1
        write_atomic(self.chunk_path(seq), data)
        e = ChunkEntry(seq, sha256_hex(data), len(data), int(frames))
        if self._log_fd is None:
            self._log_fd = os.open(self.folder / "chunks.log", os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        line = json.dumps({"seq": e.seq, "sha256": e.sha256, "bytes": e.bytes, "frames": e.frames}) + "\n"
        os.write(self._log_fd, line.encode())
        os.fsync(self._log_fd)
        m = self.manifest
        self.update_manifest(last_seq=seq, frames=m["frames"] + frames)
        return e

    def finish(self, **fields) -> dict:
        """Mark the take complete (no more chunks)."""
        return self.update_manifest(finished=True, finished_at=time.time(), **fields)

    def repair(self) -> dict:
        """Make the files consistent after a crash; returns what was done.

        Keeps the longest prefix of chunks whose files exist and match their logged SHA-256;
        adopts a fully written chunk file whose log line was lost; moves everything else to
        ``damaged/``; rewrites the log and the manifest to match.
        """
        report = {"kept": 0, "adopted": 0, "damaged": [], "removed_tmp": 0}
        chunks = self.folder / "chunks"
        for tmp in list(chunks.glob("*.tmp")) + list(self.folder.glob("*.tmp")):
            tmp.unlink()
            report["removed_tmp"] += 1
        good: list[ChunkEntry] = []
        for e in self.entries():
            p = self.chunk_path(e.seq)
            if p.is_file() and p.stat().st_size == e.bytes and sha256_hex(p.read_bytes()) == e.sha256:
                good.append(e)
            else:
                break
        # A chunk renamed into place whose log line never made it: adopt it if it decodes.
        while True:
            p = self.chunk_path(len(good))
            if not p.is_file():
                break
            data = p.read_bytes()
            try:
                arrays = decode_chunk(data)
                frames = int(arrays["joints"].shape[0])
            except Exception:
                break
            good.append(ChunkEntry(len(good), sha256_hex(data), len(data), frames))
            report["adopted"] += 1
        keep = {self.chunk_path(e.seq).name for e in good}
        for p in sorted(chunks.glob("*.npz")):
            if p.name not in keep:
                dmg = self.folder / "damaged"
                dmg.mkdir(exist_ok=True)
                os.replace(p, dmg / p.name)
                report["damaged"].append(p.name)
        log = "".join(json.dumps({"seq": e.seq, "sha256": e.sha256, "bytes": e.bytes, "frames": e.frames}) + "\n"
                      for e in good)
        write_atomic(self.folder / "chunks.log", log.encode())
        report["kept"] = len(good) - report["adopted"]
        self.update_manifest(last_seq=len(good) - 1, frames=sum(e.frames for e in good))
        return report

    def verify(self) -> list[int]:
        """Sequence numbers whose file does not match its logged checksum (empty when sound)."""
        bad = []
        for e in self.entries():
            p = self.chunk_path(e.seq)
            if not p.is_file() or sha256_hex(p.read_bytes()) != e.sha256:
                bad.append(e.seq)
        return bad


def _slug(name: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")[:40] or "take"


class Spool:
    """A folder of takes.

    Parameters
    ----------
    root : path
        Created when missing (default of the CLI: ``~/.kinegraph-capture/spool``).
    """

    def __init__(self, root: str | os.PathLike) -> None:
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)

    def create(self, name: str, *, fps: float, joint_set: str, sensor: str, intrinsics: dict,
               source: dict, joint_names: list[str] | None = None) -> Take:
        """Start a new take (locked by this process until :meth:`Take.unlock`)."""
        if not name or not name.strip():
            raise ValueError("a take needs a name, e.g. --name 'arm raise'")
        cid = uuid.uuid4().hex
        folder = self.root / f"{time.strftime('%Y%m%d-%H%M%S')}-{_slug(name)}-{cid[:8]}"
        (folder / "chunks").mkdir(parents=True)
        manifest = {
            "format": FORMAT, "name": name.strip(), "fps": float(fps), "joint_set": joint_set,
            "joint_names": joint_names, "sensor": sensor, "intrinsics": intrinsics, "source": source,
            "client_capture_id": cid, "created_at": time.time(), "last_seq": -1, "frames": 0,
            "finished": False, "interrupted": False, "dropped_frames": 0,
            "server": None, "capture_id": None, "motion_id": None, "uploaded": False,
        }
        write_atomic(folder / "manifest.json", json.dumps(manifest, indent=1, sort_keys=True).encode())
        _fsync_dir(self.root)
        take = Take(folder)
        take.lock()
        return take

    def takes(self) -> list[Take]:
        """All takes, oldest first."""
        out = []
        for p in sorted(self.root.iterdir()):
            if (p / "manifest.json").is_file():
                out.append(Take(p))
        return out

    def find(self, key: str) -> Take:
        """A take by folder name, client_capture_id (or a unique prefix of either) or name."""
        takes = self.takes()
        hits = [t for t in takes if t.id == key or t.manifest["client_capture_id"] == key]
        if not hits:
            hits = [t for t in takes if t.id.startswith(key) or t.manifest["client_capture_id"].startswith(key)]
        if not hits:
            hits = [t for t in takes if t.manifest["name"] == key]
        if len(hits) != 1:
            known = ", ".join(f"{t.id} ({t.manifest['name']})" for t in takes) or "none"
            raise ValueError(f"{'no' if not hits else 'more than one'} take matches {key!r}; takes: {known}")
        return hits[0]

    def recover(self, take: Take) -> dict | None:
        """Finish a take whose recorder died (repairing its files); None when it is fine or live."""
        if take.is_recording():
            return None
        m = take.manifest
        if m["finished"]:
            return None
        report = take.repair()
        take.finish(interrupted=True)
        return report
