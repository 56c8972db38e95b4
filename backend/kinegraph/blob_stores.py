"""The blob store the settings name: ``open_blob_store(settings)``."""

from __future__ import annotations

from typing import Any

from kinegraph.blobs import BlobStorage, BlobStore


def open_blob_store(settings: Any) -> BlobStorage:
    """``blob_url`` ``s3://bucket/prefix``: that bucket (``blobs_s3.S3BlobStore``); anything else
    (empty, ``file://``): the folder ``blob_dir`` (``blobs.BlobStore``)."""
    if (getattr(settings, "blob_url", "") or "").startswith("s3://"):
        from kinegraph.blobs_s3 import S3BlobStore

        return S3BlobStore.from_settings(settings)
    return BlobStore(settings.blob_dir)
