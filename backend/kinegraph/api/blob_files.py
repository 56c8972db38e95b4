"""Downloads of stored files, from whichever blob store: streamed through the API a block at a
time, or (``KINEGRAPH_BLOB_PRESIGNED_REDIRECTS`` with a bucket) a 307 to a presigned URL."""

from __future__ import annotations

from urllib.parse import quote

from fastapi.responses import RedirectResponse, Response, StreamingResponse

from kinegraph.api.deps import ApiError
from kinegraph.blobs import BlobStorage

#: bytes per block of a streamed download
BLOCK = 1024 * 1024


def redirect(blobs: BlobStorage, settings, key: str, *, filename: str | None = None,
             media_type: str | None = None) -> Response | None:
    """A 307 to a presigned URL of ``key`` when the settings ask for it and the store has them, else None."""
    if not settings.blob_presigned_redirects:
        return None
    url = blobs.presigned_url(key, filename=filename, media_type=media_type, expires_s=settings.blob_presign_seconds)
    if url is None:
        return None
    # the URL expires, so neither it nor the redirect may be cached longer than it lives
    return RedirectResponse(url, status_code=307, headers={"Cache-Control": "private, no-store"})


def _blocks(reader):
    with reader:
        while block := reader.read(BLOCK):
            yield block


def download(blobs: BlobStorage, settings, key: str, *, filename: str, media_type: str, missing: str) -> Response:
    """The blob ``key`` as an attachment ``filename``; 404 with ``missing`` when it is not stored."""
    try:
        r = redirect(blobs, settings, key, filename=filename, media_type=media_type)
        if r is not None:
            if not blobs.exists(key):
                raise KeyError(key)
            return r
        size, reader = blobs.size(key), blobs.open(key)
    except KeyError:
        raise ApiError(404, missing) from None
    disposition = f"attachment; filename=\"{filename}\"" if filename.isascii() else f"attachment; filename*=utf-8''{quote(filename)}"
    return StreamingResponse(_blocks(reader), media_type=media_type,
                             headers={"Content-Length": str(size), "Content-Disposition": disposition})
