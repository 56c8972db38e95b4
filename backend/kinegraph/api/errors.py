"""The ONE place where errors become HTTP answers.

``ValueError``/``TypeError`` from the core (and ``ReaderError``, a ``ValueError``) -> 422 with
their message; ``ChunkError``, ``ApiError`` and the services' ``ServiceError`` carry their own status. Every answer is JSON
``{"detail": "..."}`` (plus extra fields such as ``missing``) and, for the editor, a message code
with its parameters (``kinegraph.messages``): the error's own, ``invalid_input`` for the core's
``ValueError``/``TypeError`` (the sentence as its ``detail`` parameter) and ``invalid_request`` for a
request the schema refuses (the fields named).
"""

from __future__ import annotations

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

from kinegraph.services.errors import ServiceError


def _value_error(_request: Request, exc: Exception) -> JSONResponse:
    status = getattr(exc, "status", 422)
    if not isinstance(status, int) or not 400 <= status < 500:
        status = 422
    detail = getattr(exc, "detail", None) or str(exc) or type(exc).__name__
    return JSONResponse({"detail": detail, "code": "invalid_input", "params": {"detail": detail}}, status_code=status)


def _api_error(_request: Request, exc: ServiceError) -> JSONResponse:
    coded = {"code": exc.code, "params": exc.params} if exc.code else {}
    return JSONResponse({"detail": exc.detail, **exc.extra, **coded}, status_code=exc.status, headers=exc.headers)


def _validation_error(_request: Request, exc: RequestValidationError) -> JSONResponse:
    errors = jsonable_encoder(exc.errors())
    fields = [".".join(str(p) for p in e.get("loc", ()) if p != "body") or "body" for e in errors]
    return JSONResponse({"detail": errors, "code": "invalid_request", "params": {"fields": fields}}, status_code=422)


def install_error_handlers(app: FastAPI) -> None:
    app.add_exception_handler(ServiceError, _api_error)  # ApiError is one
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(ValueError, _value_error)
    app.add_exception_handler(TypeError, _value_error)
