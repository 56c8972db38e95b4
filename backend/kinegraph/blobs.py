"""Blob stores for frame arrays and build results: a local folder (the embedded default) or any
S3-compatible object store (``kinegraph.blobs_s3``), behind one interface, ``BlobStorage``.

Callers never need a local path to a stored object: they read bytes (``get``), a seekable stream
(``open``), or a temporary local copy (``local_copy``, removed afterwards) that a job works on;
they write bytes (``put``), a finished local file (``put_file``, e.g. from ``temp_path``) or a
folder of files (``atomic_dir``). ``kinegraph.blob_stores.open_blob_store(settings)`` picks the
store from ``KINEGRAPH_BLOB_URL`` (empty or ``file://``: the folder; ``s3://bucket/prefix``: the bucket).

The local folder: every write goes to a temporary file in the destination folder, is fsynced, and is moved into
place with ``os.replace``: a reader sees either the whole old blob, the whole new one, or none,
never half of one. Folders of results are written the same way (``atomic_dir``).

Keys are relative POSIX paths (``motions/<id>.npz``, ``versions/<id>/graph.json``); a key may not
climb out of the store. ``put_content`` stores bytes under their SHA-256.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import shutil
import tempfile
import time
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any, BinaryIO


def fsync_dir(path: Path) -> None:
    """Make a folder's new or renamed entries durable (where the platform allows; best effort)."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def check_key(key: str) -> str:
    """``key`` itself; ``ValueError`` for keys that would leave the store."""
    if not key or key.startswith("/") or "\\" in key or any(p in ("", ".", "..") for p in key.split("/")):
        raise ValueError(f"invalid blob key {key!r}: use a relative path like 'motions/abc.npz'")
    return key


class BlobCorrupt(OSError):
    """A stored object's bytes do not match the SHA-256 it was stored with."""


class BlobStorage:
    """What every blob store does (the folder ``BlobStore``, the bucket ``blobs_s3.S3BlobStore``).

    Keys are relative POSIX paths; a "folder" is every key under ``<key>/``. ``get``/``open``/
    ``local_copy`` raise ``KeyError`` for a missing key.
    """

    #: "folder" or "s3"; what /readyz and the metrics report
    kind = "abstract"

    def exists(self, key: str) -> bool:
        raise NotImplementedError

    def size(self, key: str) -> int:
        """Bytes of blob ``key`` (``KeyError`` when missing)."""
        raise NotImplementedError

    def get(self, key: str) -> bytes:
        raise NotImplementedError

    def open(self, key: str) -> BinaryIO:
        """A seekable binary reader of blob ``key`` (close it; ``KeyError`` when missing)."""
        raise NotImplementedError

    def put(self, key: str, data: bytes) -> str:
        raise NotImplementedError

    def temp_path(self, key: str) -> Path:
        raise NotImplementedError

    def put_file(self, key: str, src: str | os.PathLike) -> str:
        raise NotImplementedError

    def atomic_dir(self, key: str) -> contextlib.AbstractContextManager[Path]:
        raise NotImplementedError

    def local_copy(self, key: str) -> contextlib.AbstractContextManager[Path]:
        """A local file (blob) or folder (prefix) holding ``key``'s contents for the block's duration."""
        raise NotImplementedError

    def delete(self, key: str) -> None:
        raise NotImplementedError

    def list(self, prefix: str) -> list[str]:
        raise NotImplementedError

    def list_dirs(self, prefix: str) -> dict[str, float]:
        """Sub-folder names directly under ``prefix`` with the newest modification time (epoch s) in each."""
        raise NotImplementedError

    def sweep_temp(self, folders: list[str], max_age_s: float = 3600.0) -> int:
        raise NotImplementedError

    def presigned_url(self, key: str, *, filename: str | None = None, media_type: str | None = None,
                      expires_s: int = 300) -> str | None:
        """A time-limited URL a client can GET ``key`` from directly; None when the store has none."""
        return None

    def check(self) -> dict[str, Any]:
        """Readiness: ``{"ok": bool, ...}`` after a cheap round trip to the store; never raises."""
        raise NotImplementedError

    def put_content(self, data: bytes, prefix: str = "content") -> str:
        """Store ``data`` under ``<prefix>/<sha256>``; storing the same bytes twice is free."""
        key = f"{prefix}/{hashlib.sha256(data).hexdigest()}"
        if not self.exists(key):
            self.put(key, data)
        return key

    def close(self) -> None:
        """Release connections (nothing for the folder)."""


class BlobStore(BlobStorage):
    """Blobs as files under ``root``, written atomically (the local folder; ``LocalBlobStore``)."""

    kind = "folder"

    def __init__(self, root: str | os.PathLike) -> None:
        self.root = Path(root).resolve()
        self.root.mkdir(parents=True, exist_ok=True)

    # ------------------------------------------------------------------ keys
    def path(self, key: str) -> Path:
        """The file of ``key`` (this store only); raises ``ValueError`` for keys that leave the store."""
        return self.root / check_key(key)

    def exists(self, key: str) -> bool:
        return self.path(key).exists()

    # ------------------------------------------------------------------ write
    def put(self, key: str, data: bytes) -> str:
        """Store ``data`` under ``key`` atomically (replacing any old blob); returns the key."""
        dest = self.path(key)
        dest.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".tmp-", dir=dest.parent)
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(data)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, dest)
        except BaseException:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
            raise
        fsync_dir(dest.parent)
        return key

    def temp_path(self, key: str) -> Path:
        """A new empty temporary file (``.tmp-*``) in the folder of ``key``, for streaming a blob
        to disk before ``put_file`` moves it into place. The caller removes it if it is not moved;
        a killed process's leftovers are removed by ``sweep_temp``."""
        dest = self.path(key)
        dest.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".tmp-", dir=dest.parent)
        os.close(fd)
        return Path(tmp)

    def put_file(self, key: str, src: str | os.PathLike) -> str:
        """Move the file ``src`` (on the store's file system, e.g. from ``temp_path``) to ``key``
        atomically after fsyncing it; returns the key."""
        dest = self.path(key)
        dest.parent.mkdir(parents=True, exist_ok=True)
        with open(src, "rb") as f:
            os.fsync(f.fileno())
        os.replace(src, dest)
        fsync_dir(dest.parent)
        return key

    @contextlib.contextmanager
    def atomic_dir(self, key: str) -> Iterator[Path]:
        """Yield an empty temporary folder; on success it becomes ``key`` in one rename.

        If the block raises, the temporary folder is removed and ``key`` is untouched. An
        existing folder under ``key`` is replaced (old one moved aside, then deleted).
        """
        dest = self.path(key)
        dest.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=".tmp-", dir=dest.parent))
        try:
            yield tmp
            for dirpath, _dirs, files in os.walk(tmp):
                for name in files:
                    with open(os.path.join(dirpath, name), "rb") as f:
                        os.fsync(f.fileno())
                fsync_dir(Path(dirpath))
            old = None
            if dest.exists():
                old = dest.parent / f".old-{uuid.uuid4().hex}"
                os.replace(dest, old)
            os.replace(tmp, dest)
            fsync_dir(dest.parent)
            if old is not None:
                shutil.rmtree(old, ignore_errors=True)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise

    # ------------------------------------------------------------------ read / delete
    def get(self, key: str) -> bytes:
        """The bytes of ``key``; ``KeyError`` when there is none."""
        try:
            return self.path(key).read_bytes()
        except (FileNotFoundError, IsADirectoryError):
            raise KeyError(key) from None

    def size(self, key: str) -> int:
        p = self.path(key)
        if not p.is_file():
            raise KeyError(key)
        return p.stat().st_size

    def open(self, key: str) -> BinaryIO:
        try:
            return open(self.path(key), "rb")
        except (FileNotFoundError, IsADirectoryError):
            raise KeyError(key) from None

    @contextlib.contextmanager
    def local_copy(self, key: str) -> Iterator[Path]:
        """The file or folder itself: the folder store needs no copy (never write to it)."""
        p = self.path(key)
        if not p.exists():
            raise KeyError(key)
        yield p

    def list_dirs(self, prefix: str) -> dict[str, float]:
        p = self.path(prefix)
        if not p.is_dir():
            return {}
        return {d.name: d.stat().st_mtime for d in p.iterdir() if d.is_dir() and not d.name.startswith(".")}

    def check(self) -> dict[str, Any]:
        try:
            fd, tmp = tempfile.mkstemp(prefix=".tmp-ready-", dir=self.root)
            os.close(fd)
            os.unlink(tmp)
            usage = shutil.disk_usage(self.root)
        except OSError as exc:
            return {"ok": False, "kind": self.kind, "error": f"{type(exc).__name__}: {exc.strerror or exc}"}
        return {"ok": True, "kind": self.kind, "free_bytes": usage.free}

    def delete(self, key: str) -> None:
        """Remove a blob or a folder of blobs; missing keys are ignored."""
        p = self.path(key)
        if p.is_dir():
            shutil.rmtree(p, ignore_errors=True)
        else:
            with contextlib.suppress(FileNotFoundError):
                p.unlink()

    def list(self, prefix: str) -> list[str]:
        """Keys of the files directly under folder ``prefix`` (sorted)."""
        p = self.path(prefix)
        if not p.is_dir():
            return []
        return sorted(f"{prefix}/{c.name}" for c in p.iterdir() if c.is_file() and not c.name.startswith("."))

    def sweep_temp(self, folders: list[str], max_age_s: float = 3600.0) -> int:
        """Remove temporary leftovers (``.tmp-*``, ``.old-*``) older than ``max_age_s`` under ``folders``.

        They are what a process killed in the middle of a write leaves; younger ones may still be
        in use by a running writer and are kept. Returns how many were removed.
        """
        now, removed = time.time(), 0
        for folder in folders:
            root = self.path(folder)
            if not root.is_dir():
                continue
            for dirpath, dirs, files in os.walk(root):
                for name in [*dirs, *files]:
                    p = Path(dirpath) / name
                    if name.startswith((".tmp-", ".old-")) and now - p.lstat().st_mtime > max_age_s:
                        self.delete(str(p.relative_to(self.root).as_posix()))
                        removed += 1
                dirs[:] = [d for d in dirs if not d.startswith((".tmp-", ".old-"))]
        return removed


LocalBlobStore = BlobStore

