"""Moved to ``kinegraph.services.capture_assembly``; kept only for ``bench/finish.py``, whose owner
moves its import (then this file and its ``ignore_imports`` line in backend/pyproject.toml go)."""

from kinegraph.services.capture_assembly import CaptureHeader, ChunkRef, assemble_motion  # noqa: F401
