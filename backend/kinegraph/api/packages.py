"""Serving viewer-package files and graph.json of a version: ETag, 304, gzip, Cache-Control.

A version's files never change once it is committed (an edit makes a new version), so with a
bucket as the blob store their bytes are kept in a bounded in-memory cache (a tablet reload does
not go back to the bucket), and ``KINEGRAPH_BLOB_PRESIGNED_REDIRECTS`` sends package files as a
307 to a presigned bucket URL instead (manifest.json and graph.json always come from the API).
"""

from __future__ import annotations

import gzip
import hashlib
import re
import threading
from collections import OrderedDict
from collections.abc import Callable
from typing import Any

from fastapi import Request
from fastapi.responses import Response

from kinegraph.api.blob_files import redirect
from kinegraph.api.deps import ApiError
from kinegraph.blobs import BlobStorage
from kinegraph.db.models import GraphVersion
from kinegraph.services.store import graph_key, package_key, read_graph_json

_NAME = re.compile(r"^[A-Za-z0-9_.-]{1,100}$")
#: a share may be moved to a newer version under the same URL, so caches revalidate (ETag -> 304)
REVALIDATE = "public, no-cache"


def _etag(version: GraphVersion, name: str, data: bytes) -> str:
    return '"' + hashlib.sha256(version.id.encode() + b"/" + name.encode() + b"/" + data).hexdigest()[:32] + '"'


def _media(name: str) -> str:
    return "application/json" if name.endswith(".json") else "application/octet-stream"


class _BytesLRU:
    """Bytes by key, at most ``max_bytes`` in all, least recently used out; thread-safe."""

    def __init__(self, max_bytes: int) -> None:
        self.max_bytes, self.size = max_bytes, 0
        self.items: OrderedDict[Any, bytes] = OrderedDict()
        self.lock = threading.Lock()

    def _get_or_make(self, key: Any, make: Callable[[], bytes], keep_at_most: int) -> bytes:
        """The bytes of ``key``, else ``make()`` (outside the lock), kept when at most ``keep_at_most`` bytes."""
        with self.lock:
            hit = self.items.get(key)
            if hit is not None:
                self.items.move_to_end(key)
                return hit
        data = make()
        with self.lock:
            if key not in self.items and len(data) <= keep_at_most:
                self.items[key] = data
                self.size += len(data)
                while self.size > self.max_bytes:
                    _k, old = self.items.popitem(last=False)
                    self.size -= len(old)
        return data


class _GzipCache(_BytesLRU):
    """Gzipped bodies by ETag, so many viewers of one package compress each block once."""

    def __init__(self, max_bytes: int = 64 * 1024 * 1024) -> None:
        super().__init__(max_bytes)

    def get(self, etag: str, data: bytes) -> bytes:
        return self._get_or_make(etag, lambda: gzip.compress(data, compresslevel=5, mtime=0), self.max_bytes)


_GZIP = _GzipCache()


class _BodyCache(_BytesLRU):
    """Bytes of immutable blobs of a remote store (committed versions' files), least recently used out."""

    def __init__(self, max_bytes: int = 128 * 1024 * 1024) -> None:
        super().__init__(max_bytes)

    def get(self, blobs: BlobStorage, key: str) -> bytes:
        if blobs.kind == "folder":  # the page cache of the OS does this for a folder
            return blobs.get(key)
        return self._get_or_make((id(blobs), key), lambda: blobs.get(key), self.max_bytes // 4)


_BODIES = _BodyCache()
#: version id -> the names of its package files (for 404s without a bucket round trip when redirecting)
_NAMES: OrderedDict[tuple[int, str], frozenset[str]] = OrderedDict()


def _package_names(blobs: BlobStorage, version: GraphVersion) -> frozenset[str]:
    k = (id(blobs), version.id)
    names = _NAMES.get(k)
    if names is None:
        names = frozenset(key.rsplit("/", 1)[-1] for key in blobs.list(f"{version.blob_prefix}/package"))
        _NAMES[k] = names
        while len(_NAMES) > 1024:
            _NAMES.popitem(last=False)
    return names


def file_response(request: Request, data: bytes, etag: str, media_type: str, cache: str) -> Response:
    """``data`` with its ETag; 304 when If-None-Match matches; gzip when the client accepts it."""
    headers = {"ETag": etag, "Cache-Control": cache, "Vary": "Accept-Encoding"}
    inm = request.headers.get("if-none-match", "")
    if etag in [t.strip() for t in inm.split(",")] or inm.strip() == "*":
        return Response(status_code=304, headers=headers)
    if "gzip" in request.headers.get("accept-encoding", "").lower() and len(data) > 512:
        z = _GZIP.get(etag, data)
        if len(z) < len(data):  # quantised blocks may not shrink; then send them as they are
            data = z
            headers["Content-Encoding"] = "gzip"
    return Response(data, media_type=media_type, headers=headers)


def package_file(request: Request, blobs: BlobStorage, version: GraphVersion, name: str, cache: str = REVALIDATE) -> Response:
    """One file of a version's viewer package."""
    if not _NAME.match(name) or name.startswith("."):
        raise ApiError(404, code="package.no_file", params={"name": name})
    if not version.has_package:
        raise ApiError(404, code="package.none")
    settings = request.app.state.settings
    if name != "manifest.json" and settings.blob_presigned_redirects and blobs.kind != "folder":
        if name not in _package_names(blobs, version):
            raise ApiError(404, code="package.no_file_start", params={"name": name})
        r = redirect(blobs, settings, package_key(version, name), media_type=_media(name))
        if r is not None:
            return r
    try:
        data = _BODIES.get(blobs, package_key(version, name))
    except KeyError:
        raise ApiError(404, code="package.no_file_start", params={"name": name}) from None
    return file_response(request, data, _etag(version, name, data), _media(name), cache)


def graph_file(request: Request, blobs: BlobStorage, version: GraphVersion, cache: str) -> Response:
    """The graph.json of a version."""
    data = _BODIES.get(blobs, graph_key(version)) if blobs.kind != "folder" else read_graph_json(blobs, version)
    return file_response(request, data, _etag(version, "graph.json", data), "application/json", cache)
