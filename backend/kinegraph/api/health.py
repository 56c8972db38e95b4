"""``/healthz`` (the process is alive) and ``/readyz`` (it can do its work: database, job queue,
blob store, a job worker heard from recently), for load balancers and compose health checks.

``/readyz`` answers 200 with ``"status": "ready"`` when every check passes and 503 otherwise; each
check says its own state (``ok``, what it measured, or the kind of error: never a URL or a secret).
"""

from __future__ import annotations

import time
from typing import Any

from fastapi import FastAPI
from fastapi.responses import JSONResponse
from starlette.concurrency import run_in_threadpool


def _database(app: FastAPI) -> dict[str, Any]:
    from sqlalchemy import func, select

    from kinegraph.db.models import Job

    t0 = time.perf_counter()
    try:
        with app.state.health_engine.connect() as conn:
            queued = conn.execute(select(func.count()).select_from(Job).where(Job.status == "queued")).scalar_one()
    except Exception as exc:  # noqa: BLE001 - reported, not raised
        return {"ok": False, "error": type(exc).__name__}
    return {"ok": True, "ms": round(1000 * (time.perf_counter() - t0), 1), "queued_jobs": int(queued),
            "dialect": app.state.health_engine.dialect.name}


def readiness(app: FastAPI) -> dict[str, dict[str, Any]]:
    """Every check's state (blocking calls: run it off the event loop)."""
    checks = {"database": _database(app), "blobs": app.state.blobs.check()}
    runner = app.state.runner
    health = getattr(runner, "health", None)
    if health is None:  # a runner of the tests that keeps jobs to itself
        state = {"ok": True, "kind": type(runner).__name__}
        checks.update(queue=state, workers=state)
    else:
        checks.update(health())
    return checks


def install_health(app: FastAPI) -> None:
    @app.get("/healthz", include_in_schema=False)
    async def healthz():
        """Liveness: the process answers (on the event loop, touching nothing, so it stays fast under load)."""
        return {"status": "ok"}

    @app.get("/readyz", include_in_schema=False)
    async def readyz():
        """Readiness: database, queue, blob store and a worker, each with its state; 503 when one fails."""
        checks = await run_in_threadpool(readiness, app)
        ok = all(c.get("ok") for c in checks.values())
        return JSONResponse({"status": "ready" if ok else "not ready", "checks": checks}, 200 if ok else 503,
                            headers={"Cache-Control": "no-store"})
