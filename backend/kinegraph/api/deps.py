"""Shared dependencies: settings, database session, blob store, job runner, and the ``ApiError`` type."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Annotated, Any

from fastapi import Depends, Request
from sqlalchemy.orm import Session

from kinegraph.blobs import BlobStorage
from kinegraph.services.errors import ServiceError
from kinegraph.settings import Settings, get_settings

SettingsDep = Annotated[Settings, Depends(get_settings)]


class ApiError(ServiceError):
    """An error answer: HTTP ``status`` with ``{"detail": detail, **extra}`` and ``headers``.

    A ``ServiceError`` (``code`` and ``params`` as there) with the answer's extra fields and headers.
    """

    def __init__(self, status: int, detail: str | None = None, *, code: str | None = None,
                 params: dict[str, Any] | None = None, headers: dict[str, str] | None = None, **extra: Any) -> None:
        super().__init__(status, detail, code=code, params=params)
        self.extra, self.headers = extra, headers


def get_db(request: Request) -> Iterator[Session]:
    """A database session for one request (rolled back if the handler fails)."""
    s = request.app.state.session_factory()
    try:
        yield s
    except BaseException:
        s.rollback()
        raise
    finally:
        s.close()


def get_blobs(request: Request) -> BlobStorage:
    return request.app.state.blobs


DbDep = Annotated[Session, Depends(get_db)]
BlobsDep = Annotated[BlobStorage, Depends(get_blobs)]


def not_found(what: str, id_: str) -> ApiError:
    return ApiError(404, code="not_found", params={"what": what, "id": id_})


def get_or_404(db: Any, model: type, id_: str, what: str) -> Any:
    """The row of ``model`` with primary key ``id_``, or a 404 naming ``what`` (the lookup behind
    every ``XDep`` dependency)."""
    row = db.get(model, id_)
    if row is None:
        raise not_found(what, id_)
    return row


def get_runner(request: Request) -> Any:
    """The job runner of this app (``submit(job_id)`` after a queued job row is committed)."""
    return request.app.state.runner


RunnerDep = Annotated[Any, Depends(get_runner)]
