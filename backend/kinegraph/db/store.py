"""Moved to ``kinegraph.services.store``; kept only for ``bench/finish.py``, whose owner moves its
import (then this file and its ``ignore_imports`` line in backend/pyproject.toml go)."""

from kinegraph.services.store import motion_digest  # noqa: F401
