"""The blob store on any S3-compatible object store (AWS S3, MinIO, Ceph RGW, R2...), through boto3.

Chosen by ``KINEGRAPH_BLOB_URL=s3://bucket/prefix``; the endpoint is ``KINEGRAPH_S3_ENDPOINT_URL``
(empty: AWS, or boto3's own ``AWS_ENDPOINT_URL``), credentials come from boto3's usual chain
(``AWS_ACCESS_KEY_ID``/``AWS_SECRET_ACCESS_KEY``/``AWS_SESSION_TOKEN``, ``AWS_PROFILE``, instance
roles) and are never read or logged here.

- **Writes** are whole objects: a PUT (or a multipart upload above ``s3_multipart_bytes``) is
  atomic per object in S3, so a reader sees the old object, the new one or none. Every object
  carries its SHA-256 twice: as the S3 checksum the server verifies on upload
  (``ChecksumAlgorithm=SHA256``, per part for multipart) and in its metadata (``sha256``), which
  ``get`` and ``local_copy`` check on the way back (``BlobCorrupt`` when they differ).
- **Folders** (``atomic_dir``) are written in a local scratch folder and uploaded file by file;
  a version folder is only referred to once its database row is committed, so a half-uploaded
  folder is never served (and a start-up sweep removes orphans, as for the folder store).
- **Reads**: ``get`` (small objects), ``open`` (a seekable reader doing ranged GETs, for the
  slice reads of stored motions), ``local_copy`` (a parallel ranged download into scratch for a
  job, removed afterwards). Nothing needs a local path to a stored object.
- ``temp_path`` files live in the scratch folder (``KINEGRAPH_SCRATCH_DIR``), never in the bucket.
"""

from __future__ import annotations

import base64
import contextlib
import hashlib
import io
import os
import shutil
import tempfile
import time
from collections.abc import Iterator
from datetime import datetime, timedelta, timezone
from pathlib import Path
from typing import Any, BinaryIO

from kinegraph.blobs import BlobCorrupt, BlobStorage, check_key

#: bytes read at a time when hashing files
_BLOCK = 1 << 20


def parse_blob_url(url: str) -> tuple[str, str]:
    """``s3://bucket/some/prefix`` -> ``("bucket", "some/prefix")``; ``ValueError`` when it is not one."""
    if not url.startswith("s3://"):
        raise ValueError(f"a bucket URL starts with s3://, got {url!r}")
    bucket, _, prefix = url[5:].partition("/")
    prefix = prefix.strip("/")
    if not bucket:
        raise ValueError("KINEGRAPH_BLOB_URL names no bucket; use s3://bucket or s3://bucket/prefix")
    if prefix:
        check_key(prefix)
    return bucket, prefix


def file_sha256(path: str | os.PathLike) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(_BLOCK):
            h.update(block)
    return h.hexdigest()


class _RangedReader(io.RawIOBase):
    """A seekable reader of one object; every ``readinto`` is one ranged GET (buffered above)."""

    def __init__(self, client: Any, bucket: str, key: str, size: int) -> None:
        self._c, self._bucket, self._key, self._size, self._pos = client, bucket, key, size, 0

    def readable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def tell(self) -> int:
        return self._pos

    def seek(self, offset: int, whence: int = io.SEEK_SET) -> int:
        base = {io.SEEK_SET: 0, io.SEEK_CUR: self._pos, io.SEEK_END: self._size}[whence]
        self._pos = max(0, base + offset)
        return self._pos

    def readinto(self, b: Any) -> int:
        n = min(len(b), self._size - self._pos)
        if n <= 0:
            return 0
        r = self._c.get_object(Bucket=self._bucket, Key=self._key, Range=f"bytes={self._pos}-{self._pos + n - 1}")
        data = r["Body"].read()
        b[: len(data)] = data
        self._pos += len(data)
        return len(data)


class S3BlobStore(BlobStorage):
    """Blobs as objects ``<prefix>/<key>`` in ``bucket``."""

    kind = "s3"

    def __init__(self, client: Any, bucket: str, prefix: str = "", *, scratch: str | os.PathLike,
                 multipart_bytes: int = 16 * 1024 * 1024, check_client: Any = None) -> None:
        from boto3.s3.transfer import TransferConfig

        self.client, self.bucket, self.prefix = client, bucket, prefix.strip("/")
        #: readiness probes: short timeouts, no retries, so /readyz answers within seconds when the store is away
        self.check_client = check_client or client
        self.scratch = Path(scratch).resolve()
        self.scratch.mkdir(parents=True, exist_ok=True)
        self.transfer = TransferConfig(multipart_threshold=multipart_bytes, multipart_chunksize=multipart_bytes,
                                       max_concurrency=4, use_threads=True)

    @classmethod
    def from_settings(cls, settings: Any) -> "S3BlobStore":
        import boto3
        from botocore.config import Config

        bucket, prefix = parse_blob_url(settings.blob_url)
        style = settings.s3_addressing_style
        if style == "auto" and settings.s3_endpoint_url:
            style = "path"  # MinIO, Ceph and local servers are reached by address, not by bucket host name
        cfg = Config(s3={"addressing_style": style}, retries={"max_attempts": 5, "mode": "standard"},
                     max_pool_connections=32, connect_timeout=5, read_timeout=60)
        session = boto3.session.Session()
        kw = {"endpoint_url": settings.s3_endpoint_url or None, "region_name": settings.s3_region or None}
        client = session.client("s3", config=cfg, **kw)
        probe = session.client("s3", config=cfg.merge(Config(retries={"max_attempts": 1, "mode": "standard"},
                                                             connect_timeout=2, read_timeout=3)), **kw)
        return cls(client, bucket, prefix, scratch=settings.scratch_dir, multipart_bytes=settings.s3_multipart_bytes,
                   check_client=probe)

    # ------------------------------------------------------------------ keys
    def _k(self, key: str) -> str:
        check_key(key)
        return f"{self.prefix}/{key}" if self.prefix else key

    def _rel(self, full: str) -> str:
        return full[len(self.prefix) + 1:] if self.prefix else full

    @staticmethod
    def _missing(exc: Exception) -> bool:
        code = str(getattr(exc, "response", {}).get("Error", {}).get("Code", ""))
        return code in ("404", "NoSuchKey", "NotFound")

    def _head(self, key: str) -> dict[str, Any] | None:
        from botocore.exceptions import ClientError

        try:
            return self.client.head_object(Bucket=self.bucket, Key=self._k(key))
        except ClientError as exc:
            if self._missing(exc):
                return None
            raise

    def _objects(self, prefix: str, delimiter: bool = False) -> Iterator[dict[str, Any]]:
        """Pages of list_objects_v2 under the full key ``prefix`` (``Contents``/``CommonPrefixes``)."""
        kw: dict[str, Any] = {"Bucket": self.bucket, "Prefix": prefix}
        if delimiter:
            kw["Delimiter"] = "/"
        yield from self.client.get_paginator("list_objects_v2").paginate(**kw)

    # ------------------------------------------------------------------ read
    def exists(self, key: str) -> bool:
        return self._head(key) is not None

    def size(self, key: str) -> int:
        h = self._head(key)
        if h is None:
            raise KeyError(key)
        return int(h["ContentLength"])

    def get(self, key: str) -> bytes:
        from botocore.exceptions import ClientError

        try:
            r = self.client.get_object(Bucket=self.bucket, Key=self._k(key))
        except ClientError as exc:
            if self._missing(exc):
                raise KeyError(key) from None
            raise
        data = r["Body"].read()
        want = (r.get("Metadata") or {}).get("sha256")
        if want and hashlib.sha256(data).hexdigest() != want:
            raise BlobCorrupt(f"blob {key!r} does not match its SHA-256; it was damaged in storage or on the way")
        return data

    def open(self, key: str) -> BinaryIO:
        size = self.size(key)
        return io.BufferedReader(_RangedReader(self.client, self.bucket, self._k(key), size), buffer_size=256 * 1024)

    def _download(self, full: str, dest: Path) -> None:
        dest.parent.mkdir(parents=True, exist_ok=True)
        self.client.download_file(self.bucket, full, str(dest), Config=self.transfer)
        want = (self.client.head_object(Bucket=self.bucket, Key=full).get("Metadata") or {}).get("sha256")
        if want and file_sha256(dest) != want:
            raise BlobCorrupt(f"blob {self._rel(full)!r} does not match its SHA-256")

    @contextlib.contextmanager
    def local_copy(self, key: str) -> Iterator[Path]:
        """Download ``key`` (an object, or every object under ``key/``) into scratch; removed after the block."""
        tmp = Path(tempfile.mkdtemp(prefix=".tmp-copy-", dir=self.scratch))
        try:
            name = key.rsplit("/", 1)[-1]
            if self._head(key) is not None:
                self._download(self._k(key), tmp / name)
                yield tmp / name
                return
            base = self._k(key) + "/"
            found = False
            for page in self._objects(base):
                for o in page.get("Contents", []):
                    rel = o["Key"][len(base):]
                    check_key(rel)
                    self._download(o["Key"], tmp / name / rel)
                    found = True
            if not found:
                raise KeyError(key)
            yield tmp / name
        finally:
            shutil.rmtree(tmp, ignore_errors=True)

    def list(self, prefix: str) -> list[str]:
        out = []
        for page in self._objects(self._k(prefix) + "/", delimiter=True):
            for o in page.get("Contents", []):
                rel = self._rel(o["Key"])
                if not rel.rsplit("/", 1)[-1].startswith("."):
                    out.append(rel)
        return sorted(out)

    def list_dirs(self, prefix: str) -> dict[str, float]:
        base = self._k(prefix) + "/"
        dirs: dict[str, float] = {}
        for page in self._objects(base):
            for o in page.get("Contents", []):
                rest = o["Key"][len(base):]
                if "/" not in rest or rest.startswith("."):
                    continue
                name = rest.split("/", 1)[0]
                dirs[name] = max(dirs.get(name, 0.0), o["LastModified"].timestamp())
        return dirs

    # ------------------------------------------------------------------ write
    def _extra(self, sha: str) -> dict[str, Any]:
        return {"Metadata": {"sha256": sha}, "ChecksumAlgorithm": "SHA256"}

    def put(self, key: str, data: bytes) -> str:
        digest = hashlib.sha256(data)
        if len(data) > self.transfer.multipart_threshold:  # large: in parts, each with its checksum
            self.client.upload_fileobj(io.BytesIO(data), self.bucket, self._k(key), ExtraArgs=self._extra(digest.hexdigest()),
                                       Config=self.transfer)
            return key
        self.client.put_object(Bucket=self.bucket, Key=self._k(key), Body=data,
                               ChecksumSHA256=base64.b64encode(digest.digest()).decode(),
                               Metadata={"sha256": digest.hexdigest()})
        return key

    def temp_path(self, key: str) -> Path:
        check_key(key)
        fd, tmp = tempfile.mkstemp(prefix=".tmp-", dir=self.scratch)
        os.close(fd)
        return Path(tmp)

    def _upload(self, src: str | os.PathLike, full: str) -> None:
        self.client.upload_file(str(src), self.bucket, full, ExtraArgs=self._extra(file_sha256(src)), Config=self.transfer)

    def put_file(self, key: str, src: str | os.PathLike) -> str:
        """Upload the local file ``src`` (multipart when large) to ``key``, then remove ``src``."""
        self._upload(src, self._k(key))
        with contextlib.suppress(FileNotFoundError):
            os.unlink(src)
        return key

    @contextlib.contextmanager
    def atomic_dir(self, key: str) -> Iterator[Path]:
        """Yield an empty scratch folder; on success its files replace everything under ``key/``.

        If the block (or an upload) raises, what was uploaded is removed again and nothing
        older under ``key`` is touched.
        """
        base = self._k(key) + "/"
        tmp = Path(tempfile.mkdtemp(prefix=".tmp-dir-", dir=self.scratch))
        uploaded: list[str] = []
        try:
            yield tmp
            for dirpath, _dirs, files in os.walk(tmp):
                for name in files:
                    p = Path(dirpath) / name
                    full = base + p.relative_to(tmp).as_posix()
                    self._upload(p, full)
                    uploaded.append(full)
            keep = set(uploaded)
            self._delete_full([o["Key"] for page in self._objects(base) for o in page.get("Contents", [])
                               if o["Key"] not in keep])
        except BaseException:
            with contextlib.suppress(Exception):
                self._delete_full(uploaded)
            raise
        finally:
            shutil.rmtree(tmp, ignore_errors=True)

    # ------------------------------------------------------------------ delete / sweep
    def _delete_full(self, keys: list[str]) -> None:
        for i in range(0, len(keys), 1000):
            batch = keys[i:i + 1000]
            if batch:
                self.client.delete_objects(Bucket=self.bucket, Delete={"Objects": [{"Key": k} for k in batch], "Quiet": True})

    def delete(self, key: str) -> None:
        """Remove object ``key`` and every object under ``key/``; missing keys are ignored."""
        full = self._k(key)
        keys = [o["Key"] for page in self._objects(full + "/") for o in page.get("Contents", [])]
        self._delete_full([full, *keys])

    def sweep_temp(self, folders: list[str], max_age_s: float = 3600.0) -> int:
        """Remove scratch leftovers and abort multipart uploads under ``folders`` older than ``max_age_s``."""
        now, removed = time.time(), 0
        for p in self.scratch.iterdir():
            if p.name.startswith(".tmp-") and now - p.lstat().st_mtime > max_age_s:
                if p.is_dir():
                    shutil.rmtree(p, ignore_errors=True)
                else:
                    with contextlib.suppress(FileNotFoundError):
                        p.unlink()
                removed += 1
        cutoff = datetime.now(timezone.utc) - timedelta(seconds=max_age_s)
        for folder in folders:
            for page in self.client.get_paginator("list_multipart_uploads").paginate(
                    Bucket=self.bucket, Prefix=self._k(folder) + "/"):
                for u in page.get("Uploads", []):
                    if u["Initiated"] < cutoff:
                        self.client.abort_multipart_upload(Bucket=self.bucket, Key=u["Key"], UploadId=u["UploadId"])
                        removed += 1
        return removed

    # ------------------------------------------------------------------ serve / health
    def presigned_url(self, key: str, *, filename: str | None = None, media_type: str | None = None,
                      expires_s: int = 300) -> str | None:
        params: dict[str, Any] = {"Bucket": self.bucket, "Key": self._k(key)}
        if filename:
            params["ResponseContentDisposition"] = f'attachment; filename="{filename}"'
        if media_type:
            params["ResponseContentType"] = media_type
        return self.client.generate_presigned_url("get_object", Params=params, ExpiresIn=int(expires_s))

    def check(self) -> dict[str, Any]:
        t0 = time.perf_counter()
        try:
            self.check_client.head_bucket(Bucket=self.bucket)
        except Exception as exc:  # noqa: BLE001 - readiness reports, never raises; no URL or secret in it
            code = getattr(exc, "response", {}).get("Error", {}).get("Code") if hasattr(exc, "response") else None
            return {"ok": False, "kind": self.kind, "bucket": self.bucket, "error": f"{type(exc).__name__}{f' {code}' if code else ''}"}
        return {"ok": True, "kind": self.kind, "bucket": self.bucket, "ms": round(1000 * (time.perf_counter() - t0), 1)}

    def close(self) -> None:
        for c in {id(self.client): self.client, id(self.check_client): self.check_client}.values():
            with contextlib.suppress(Exception):
                c.close()
