"""The FastAPI application: ``create_app(settings)``.

Start-up runs the migrations (``alembic upgrade head``), makes sure an admin token exists
(printing a generated one once, to the terminal, never to the log), opens the blob store and
starts the job runner. Routes: the API under ``/api/v1``, OpenAPI at ``/docs``, the tablet
viewer at ``/v/{token}`` (``viewer/index.html``; assets under ``/v/``), the editor at ``/``.
"""

from __future__ import annotations

import logging
import sys
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from fastapi import FastAPI, HTTPException
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse

from kinegraph.api import api_router
from kinegraph.api.errors import install_error_handlers
from kinegraph.api.health import install_health
from kinegraph.api.observe import install_observe
from kinegraph.api.limits import BodyLimitMiddleware
from kinegraph.api.auth import ensure_admin
from kinegraph.blob_stores import open_blob_store
from kinegraph.services.chunk_cleanup import sweep_finished_chunks
from kinegraph.db.session import make_engine, make_session_factory, migrate, session_scope
from kinegraph.services.store import sweep_orphan_versions
from kinegraph.api.docs_ui import install_docs
from kinegraph.jobs.context import JobContext
from kinegraph.security_headers import SecurityHeadersMiddleware, html_page
from kinegraph.settings import Settings, get_settings


def make_runner(ctx: JobContext, kind: str) -> Any:
    """The job runner named by ``kind``: ``inprocess``, ``celery`` or ``inline`` (tests)."""
    if kind == "celery":
        from kinegraph.jobs.celery_app import CeleryRunner

        return CeleryRunner(ctx)
    from kinegraph.jobs.inprocess import InlineRunner, InProcessRunner

    return InlineRunner(ctx) if kind == "inline" else InProcessRunner(ctx)


def prepare(settings: Settings) -> str | None:
    """Migrate the database and make sure an admin token exists; returns a newly generated one."""
    if settings.migrate_on_start:
        migrate(settings.database_url)
    engine = make_engine(settings.database_url)
    try:
        with session_scope(make_session_factory(engine)) as db:
            return ensure_admin(db, settings)
    finally:
        engine.dispose()


#: Longest path segment a file system names (NAME_MAX): longer ones are no file of ours.
_MAX_SEGMENT = 255


def _long_segment(path: str) -> JSONResponse | None:
    """414 for a path with a segment over 255 bytes (the OS refuses to look such a name up)."""
    longest = max((len(seg.encode()) for seg in path.split("/")), default=0)
    if longest <= _MAX_SEGMENT:
        return None
    return JSONResponse({"detail": f"a path segment is {longest} bytes long, more than {_MAX_SEGMENT}; "
                                   f"no page or file has such a name"}, 414)


def _safe_file(root: Path, rel: str) -> Path | None:
    root = root.resolve()
    p = (root / rel).resolve()
    if p != root and root not in p.parents:
        return None
    if any(part.startswith(".") for part in Path(rel).parts):
        return None
    return p if p.is_file() else None


def _app_file(root: Path, path: str) -> Path | None:
    """The file ``path`` of a browser app's folder, else the app's index.html (None when neither is there)."""
    f = _safe_file(root, path) if path else None
    return f if f is not None else _safe_file(root, "index.html")


def _mount_static(app: FastAPI, settings: Settings) -> None:
    @app.get("/v/{path:path}", include_in_schema=False)
    def viewer(path: str):
        """The tablet viewer: assets of viewer/, and viewer/index.html for /v/{token}."""
        if (too_long := _long_segment(path)) is not None:
            return too_long
        f = _app_file(settings.viewer_dir, path)
        if f is None:
            return JSONResponse({"detail": "the viewer app is not installed on this server (viewer/index.html)"}, 404)
        return _file(f)

    @app.get("/{path:path}", include_in_schema=False)
    def editor(path: str):
        """The editor app of frontend/ (its index.html for unknown paths)."""
        if path.startswith("api/"):
            raise HTTPException(404, f"no API route /{path[:300]}")
        if (too_long := _long_segment(path)) is not None:
            return too_long
        f = _app_file(settings.frontend_dir, path)
        if f is None:
            return HTMLResponse("<!doctype html><title>kinegraph</title><h1>kinegraph server</h1>"
                                "<p>The editor is not installed here. The API is documented at "
                                "<a href='/docs'>/docs</a>.</p>")
        return _file(f)


def _file(f: Path):
    """A file of the editor or the viewer; HTML pages with their security headers."""
    if f.suffix.lower() in (".html", ".htm"):
        return html_page(f, headers={"Cache-Control": "no-cache"})
    return FileResponse(f, headers={"Cache-Control": "no-cache"})


def create_app(settings: Settings | None = None, runner: str | None = None) -> FastAPI:
    """The application for ``settings`` (default: ``get_settings()``).

    ``runner`` overrides ``settings.job_runner``; ``"inline"`` runs jobs in the request (tests).
    """
    settings = settings or get_settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        new_admin = prepare(settings)
        if new_admin:
            print(f"kinegraph: created the admin token (shown only now, stored hashed):\n  {new_admin}",
                  file=sys.stderr, flush=True)
        app.state.new_admin_token = new_admin
        engine = make_engine(settings.database_url)
        app.state.engine = engine
        app.state.health_engine = make_engine(settings.database_url)
        app.state.session_factory = make_session_factory(engine)
        app.state.blobs = open_blob_store(settings)
        reachable = app.state.blobs.check()
        if reachable["ok"]:
            app.state.blobs.sweep_temp(["versions", "motions", "captures"])
            with app.state.session_factory() as db:
                sweep_orphan_versions(db, app.state.blobs)
            # chunk files of captures finished just before a stop (removed after the commit)
            sweep_finished_chunks(app.state.session_factory, app.state.blobs, keep=settings.keep_capture_chunks)
        else:  # serve anyway: /readyz says what is wrong, and the next start sweeps
            logging.getLogger("kinegraph").warning("the blob store does not answer (%s); start-up sweeps skipped",
                                                   reachable.get("error", "?"))
        ctx = JobContext(settings, app.state.session_factory, app.state.blobs)
        app.state.runner = make_runner(ctx, runner or settings.job_runner)
        if settings.start_runner or runner == "inline":
            app.state.runner.start()
        try:
            yield
        finally:
            app.state.runner.stop()
            engine.dispose()
            app.state.health_engine.dispose()

    app = FastAPI(title="kinegraph", version="1", lifespan=lifespan, docs_url=None, redoc_url=None,
                  description="Turn depth-camera captures into interactive motion graphs. "
                              "Authenticate with `Authorization: Bearer <token>`.")
    app.dependency_overrides[get_settings] = lambda: settings
    app.state.settings = settings
    install_error_handlers(app)
    app.include_router(api_router)
    install_docs(app)  # /docs with Swagger UI served locally (no CDN)
    # /healthz, /readyz; the readiness checks use a connection pool of their own (health_engine), so they
    # answer while every pooled connection serves uploads and downloads (issue 13, case 6)
    install_health(app)
    install_observe(app, settings)  # request ids, metrics, /metrics; JSON request logs
    if settings.cors_origins:
        app.add_middleware(CORSMiddleware, allow_origins=settings.cors_origins, allow_methods=["*"],
                           allow_headers=["Authorization", "Content-Type", "X-Chunk-SHA256", "If-None-Match"],
                           expose_headers=["ETag"])
    app.add_middleware(BodyLimitMiddleware, limit=settings.max_upload_bytes, timeout=settings.body_read_timeout_s)
    app.add_middleware(SecurityHeadersMiddleware)  # outermost: every answer, errors included
    _mount_static(app, settings)
    return app
