"""Structured logs: JSON lines (``KINEGRAPH_LOG_FORMAT=json``) carrying the request id, the job id
and the name of the caller's token, on the API and on the workers alike.

The context lives in one context variable holding a small dict: the request middleware
(``api/observe.py``) puts a fresh one in place per request, the token dependency adds the
token's *name* to it (never the token), and ``jobs.functions.run_job`` binds the job id. Code that
logs needs nothing special: every record gets the fields of the context it was logged in.
A record may add its own fields with ``extra={"fields": {...}}``.
"""

from __future__ import annotations

import contextlib
import json
import logging
import sys
import time
from collections.abc import Iterator
from contextvars import ContextVar
from typing import Any

_CTX: ContextVar[dict[str, Any] | None] = ContextVar("kinegraph_log_context", default=None)


def context() -> dict[str, Any]:
    """The fields of the current context (a copy)."""
    return dict(_CTX.get() or {})


def begin(**fields: Any):
    """Start a new context holding ``fields``; returns the token for ``end``."""
    return _CTX.set(dict(fields))


def end(token) -> None:
    _CTX.reset(token)


def annotate(**fields: Any) -> None:
    """Add fields to the current context in place (seen by the code that began it, e.g. the request
    middleware, even from a worker thread of the same request)."""
    d = _CTX.get()
    if d is not None:
        d.update(fields)


@contextlib.contextmanager
def bound(**fields: Any) -> Iterator[None]:
    """A nested context: the current fields plus ``fields``, for the block."""
    token = _CTX.set({**(_CTX.get() or {}), **fields})
    try:
        yield
    finally:
        _CTX.reset(token)


class JsonFormatter(logging.Formatter):
    """One JSON object a line: ts, level, logger, msg, the context's fields, a record's own ``fields``, exc."""

    def format(self, record: logging.LogRecord) -> str:
        doc: dict[str, Any] = {
            "ts": time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime(record.created)) + f".{int(record.msecs):03d}Z",
            "level": record.levelname.lower(), "logger": record.name, "msg": record.getMessage(),
        }
        doc.update(_CTX.get() or {})
        extra = getattr(record, "fields", None)
        if isinstance(extra, dict):
            doc.update(extra)
        if record.exc_info:
            doc["exc"] = self.formatException(record.exc_info)
        return json.dumps(doc, default=str, ensure_ascii=False)


def configure(fmt: str, level: int = logging.INFO) -> None:
    """``json``: the root logger writes JSON lines to stderr and uvicorn's and Celery's loggers go
    through it. ``text`` leaves logging as it was (the embedded default)."""
    if fmt != "json":
        return
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(JsonFormatter())
    root = logging.getLogger()
    for h in list(root.handlers):
        root.removeHandler(h)
    root.addHandler(handler)
    root.setLevel(level)
    for name in ("uvicorn", "uvicorn.error", "uvicorn.access", "celery", "celery.app.trace"):
        lg = logging.getLogger(name)
        for h in list(lg.handlers):
            lg.removeHandler(h)
        lg.propagate = True
