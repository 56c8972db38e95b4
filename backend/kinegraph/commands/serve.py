"""``kinegraph serve``: the whole service on one machine (SQLite, local blobs, in-process jobs).

``--demo`` first makes (once) a demo animation from the synthetic demo motions, builds and
publishes it, and prints the editor URL, the viewer URL with its QR code, and — the first time
— the admin token.
"""

from __future__ import annotations

import argparse
import logging
import re
import sys
from pathlib import Path

HELP = "run the server (API, editor, viewer, jobs) on this machine"

#: share tokens in request paths are secrets: the access log shows them redacted
_TOKEN_PATH = re.compile(r"(/v/|/api/v1/public/)[A-Za-z0-9_-]{8,}")


class RedactShareTokens(logging.Filter):
    """Replace share tokens in log records (uvicorn's access log) with ``***``."""

    def filter(self, record: logging.LogRecord) -> bool:
        if record.args:
            record.args = tuple(_TOKEN_PATH.sub(r"\1***", a) if isinstance(a, str) else a for a in record.args)
        if isinstance(record.msg, str):
            record.msg = _TOKEN_PATH.sub(r"\1***", record.msg)
        return True


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", help="bind address (default 127.0.0.1; 0.0.0.0 lets tablets on the network connect)")
    p.add_argument("--port", type=int, help="port (default 8000)")
    p.add_argument("--data", type=Path, help="data folder for the database and blobs (default ./data)")
    p.add_argument("--demo", action="store_true", help="create, build and publish a demo animation first")
    p.add_argument("--runner", choices=["inprocess", "celery"], help="job runner (default: settings)")


def make_settings(args: argparse.Namespace):
    from kinegraph.settings import load_settings

    kw = {}
    if args.host:
        kw["host"] = args.host
    if args.port:
        kw["port"] = args.port
    if args.data:
        kw["data_dir"] = args.data
    if getattr(args, "runner", None):
        kw["job_runner"] = args.runner
    return load_settings(**kw)


def demo_motions() -> list:
    """The synthetic demo motions, with clouds when the workload module provides them."""
    try:
        from kinegraph.motion.synth.workloads import demo_motions_with_clouds
    except ImportError:
        from kinegraph.motion.synth.synthetic import demo_motions as plain

        return plain()
    return demo_motions_with_clouds()


def ensure_demo(settings) -> tuple[str, str]:
    """Create (once), build and publish the demo animation; returns (animation id, share token)."""
    from sqlalchemy import select

    from kinegraph.blob_stores import open_blob_store
    from kinegraph.db.models import Animation, GraphVersion, Share
    from kinegraph.db.session import make_engine, make_session_factory
    from kinegraph.services.publishing import publish
    from kinegraph.services.store import store_motion
    from kinegraph.jobs.context import JobContext
    from kinegraph.jobs.functions import run_job
    from kinegraph.jobs.rows import new_job

    engine = make_engine(settings.database_url)
    factory = make_session_factory(engine)
    blobs = open_blob_store(settings)
    try:
        with factory() as db:
            anim = db.scalar(select(Animation).where(Animation.demo.is_(True)).order_by(Animation.created_at))
            if anim is None:
                print("kinegraph: creating the demo animation from the synthetic demo motions ...", file=sys.stderr)
                rows = [store_motion(db, blobs, m) for m in demo_motions()]
                db.flush()
                anim = Animation(name="demo", motion_ids=[r.id for r in rows], preset="default", overrides={}, demo=True)
                db.add(anim)
                db.commit()
            version = db.get(GraphVersion, anim.current_version_id) if anim.current_version_id else None
            if version is None or not version.has_package:  # never built, or built before the encoder worked
                print("kinegraph: building the demo animation ...", file=sys.stderr)
                job = new_job(db, "build", anim.id)
                db.commit()
                status = run_job(JobContext(settings, factory, blobs), job.id)
                db.refresh(job)
                if status != "succeeded":
                    raise RuntimeError(f"building the demo failed: {job.error}")
                db.refresh(anim)
            share = db.scalar(select(Share).where(Share.animation_id == anim.id, Share.revoked_at.is_(None),
                                                  Share.version_id == anim.current_version_id))
            if share is None:
                share = publish(db, anim.id)
                db.commit()
            return anim.id, share.token
    finally:
        engine.dispose()


_LOOPBACK = ("127.0.0.1", "localhost", "::1")


def local_base_url(settings) -> str:
    """Where a browser on this machine reaches the server: bound to loopback only, the LAN address
    in ``public_base_url`` refuses connections, so the loopback address is printed instead."""
    if settings.host in _LOOPBACK:
        host = "[::1]" if settings.host == "::1" else settings.host
        return f"http://{host}:{settings.port}"
    return settings.public_base_url


def print_links(settings, token: str | None) -> None:
    base = local_base_url(settings)
    print(f"\n  editor:  {base}/", file=sys.stderr)
    if token:
        import segno

        url = settings.share_url(token)
        print(f"  viewer:  {url}\n", file=sys.stderr)
        segno.make(url, error="m").terminal(out=sys.stderr, compact=True)
    print(f"  API:     {base}/docs\n", file=sys.stderr, flush=True)
    if settings.host in _LOOPBACK:
        print("  (listening on loopback only: start with --host 0.0.0.0 so tablets on the network can connect)\n",
              file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> int:
    import uvicorn

    from kinegraph import logs
    from kinegraph.app import create_app, prepare

    settings = make_settings(args)
    logs.configure(settings.log_format)
    new_admin = prepare(settings)
    if new_admin:
        print(f"kinegraph: created the admin token (shown only now, stored hashed):\n  {new_admin}\n",
              file=sys.stderr, flush=True)
    token = None
    if args.demo:
        _anim, token = ensure_demo(settings)
    print_links(settings, token)
    logging.getLogger("uvicorn.access").addFilter(RedactShareTokens())
    app = create_app(settings.model_copy(update={"migrate_on_start": False}))
    # keep-alive: longer than clients' own idle timeouts (Node's fetch 4 s, httpx 5 s), so a client
    # never reuses a connection the server is closing at that moment ("fetch failed: other side
    # closed"); uvicorn's default is 5 s
    # JSON logs: uvicorn logs through the root logger, and the app's own request line (with the request id
    # and the route template, never a share token) replaces uvicorn's access line
    json_logs = settings.log_format == "json"
    extra = {"log_config": None, "access_log": False} if json_logs else {}
    uvicorn.run(app, host=settings.host, port=settings.port, log_level="info", proxy_headers=False,
                timeout_keep_alive=settings.keep_alive_seconds, **extra)
    return 0
