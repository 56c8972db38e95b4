"""Request ids, request logs and Prometheus metrics (``/metrics``).

``ObserveMiddleware`` (pure ASGI, so streamed answers are timed to their last byte) takes the
request id from ``X-Request-ID`` (or makes one), returns it in the same header, starts the log
context (``kinegraph.logs``), counts and times every request by its *route template* (never a
path holding a share token), counts uploaded body bytes, and logs one ``request`` line per
request when logs are JSON.

``/metrics`` answers only with ``Authorization: Bearer <KINEGRAPH_METRICS_TOKEN>`` (404 when the
setting is unset). Besides the request figures it reports, read when scraped: jobs by kind and
status with their durations (from the job table, so every worker's jobs count), queue depth,
workers seen, and active viewers of each share (distinct clients of its public routes within
the last ``VIEWER_WINDOW_S`` seconds, by share id).
"""

from __future__ import annotations

import hashlib
import hmac
import logging
import re
import threading
import time
import uuid
from typing import Any

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse, Response

from kinegraph import logs

log = logging.getLogger("kinegraph.request")

REQUEST_ID = "x-request-id"
_RID = re.compile(r"^[A-Za-z0-9._:-]{1,128}$")
#: a viewer counts as active this long after its last request, seconds
VIEWER_WINDOW_S = 60.0
#: job durations, seconds (a build takes seconds to minutes)
JOB_BUCKETS = (0.5, 1, 2, 5, 10, 30, 60, 120, 300, 600, 1800, 3600)


class ViewerTracker:
    """Distinct clients per share seen within a window (a client: address and user agent, hashed)."""

    def __init__(self, window_s: float = VIEWER_WINDOW_S) -> None:
        self.window_s = window_s
        self._seen: dict[str, dict[str, float]] = {}
        self._lock = threading.Lock()

    def seen(self, share_id: str, request: Request) -> None:
        host = request.client.host if request.client else "?"
        client = hashlib.sha256(f"{host}|{request.headers.get('user-agent', '')}".encode()).hexdigest()[:16]
        now = time.monotonic()
        with self._lock:
            self._seen.setdefault(share_id, {})[client] = now

    def active(self) -> dict[str, int]:
        cutoff = time.monotonic() - self.window_s
        with self._lock:
            for sid in list(self._seen):
                clients = {c: t for c, t in self._seen[sid].items() if t >= cutoff}
                if clients:
                    self._seen[sid] = clients
                else:
                    del self._seen[sid]
            return {sid: len(c) for sid, c in self._seen.items()}


class Metrics:
    """The app's own registry (so several apps in one process, e.g. tests, do not clash)."""

    def __init__(self, app: FastAPI) -> None:
        from prometheus_client import CollectorRegistry, Counter, Histogram

        self.app = app
        self.registry = CollectorRegistry()
        self.requests = Counter("kinegraph_http_requests", "HTTP requests by route template and status",
                                ["method", "route", "status"], registry=self.registry)
        self.latency = Histogram("kinegraph_http_request_duration_seconds", "HTTP request time to the last byte",
                                 ["method", "route"], registry=self.registry,
                                 buckets=(0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60))
        self.upload = Counter("kinegraph_upload_bytes", "Request body bytes received by route template",
                              ["route"], registry=self.registry)
        self.registry.register(_StateCollector(app))

    def observe(self, method: str, route: str, status: int, seconds: float, body_bytes: int) -> None:
        self.requests.labels(method, route, str(status)).inc()
        self.latency.labels(method, route).observe(seconds)
        if body_bytes:
            self.upload.labels(route).inc(body_bytes)


class _StateCollector:
    """Figures read from the job table, the runner and the viewer tracker when scraped."""

    def __init__(self, app: FastAPI) -> None:
        self.app = app

    def describe(self):
        return []

    def collect(self):
        from prometheus_client.core import GaugeMetricFamily, HistogramMetricFamily
        from sqlalchemy import func, select

        from kinegraph.db.models import Job

        state = self.app.state
        jobs = GaugeMetricFamily("kinegraph_jobs", "Jobs in the job table by kind and status", labels=["kind", "status"])
        durations = HistogramMetricFamily("kinegraph_job_duration_seconds",
                                          "Run time of ended jobs (started to finished) by kind and status",
                                          labels=["kind", "status"])
        queued = 0
        try:
            with state.session_factory() as s:
                for kind, status, n in s.execute(select(Job.kind, Job.status, func.count()).group_by(Job.kind, Job.status)):
                    jobs.add_metric([kind, status], n)
                    queued += n if status == "queued" else 0
                by: dict[tuple[str, str], list[float]] = {}
                rows = s.execute(select(Job.kind, Job.status, Job.started_at, Job.finished_at)
                                 .where(Job.started_at.is_not(None), Job.finished_at.is_not(None)))
                for kind, status, a, b in rows:
                    by.setdefault((kind, status), []).append(max(0.0, (b - a).total_seconds()))
            for (kind, status), ds in sorted(by.items()):
                buckets = [(str(float(le)), sum(d <= le for d in ds)) for le in JOB_BUCKETS] + [("+Inf", len(ds))]
                durations.add_metric([kind, status], buckets, sum(ds))
        except Exception:  # noqa: BLE001 - a scrape must not fail because the database is away
            log.warning("metrics: the job table could not be read")
        yield jobs
        yield durations
        health = getattr(state.runner, "health", None)
        h = health() if health else {}
        depth = (h.get("queue") or {}).get("depth")
        q = GaugeMetricFamily("kinegraph_queue_depth", "Jobs waiting: messages in the Celery queue, else queued job rows")
        q.add_metric([], queued if depth is None else depth)
        yield q
        w = GaugeMetricFamily("kinegraph_workers_seen", "Job workers heard from recently")
        w.add_metric([], (h.get("workers") or {}).get("count", 0))
        yield w
        v = GaugeMetricFamily("kinegraph_share_viewers_active",
                              f"Distinct viewers of a share within the last {VIEWER_WINDOW_S:.0f} s", labels=["share"])
        for sid, n in sorted(state.viewers.active().items()):
            v.add_metric([sid], n)
        yield v


def _template(scope) -> str:
    """The matched route's path template (``/api/v1/public/{token}/...``), "unmatched" when none."""
    # routes of included routers: FastAPI keeps the full template on the effective route context
    effective = (scope.get("fastapi") or {}).get("effective_route_context") if isinstance(scope.get("fastapi"), dict) else None
    return getattr(effective, "path", None) or getattr(scope.get("route"), "path", None) or "unmatched"


class ObserveMiddleware:
    def __init__(self, app, metrics: Metrics, log_requests: bool) -> None:
        self.app, self.metrics, self.log_requests = app, metrics, log_requests

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        rid = next((v.decode("latin-1") for k, v in scope.get("headers", []) if k == b"x-request-id"), "")
        if not _RID.match(rid):
            rid = uuid.uuid4().hex
        ctx = logs.begin(request_id=rid)
        t0, status, body = time.perf_counter(), 500, 0

        async def receive_counted():
            nonlocal body
            msg = await receive()
            if msg["type"] == "http.request":
                body += len(msg.get("body", b""))
            return msg

        async def send_with_id(msg):
            nonlocal status
            if msg["type"] == "http.response.start":
                status = msg["status"]
                msg = {**msg, "headers": [*msg.get("headers", []), (b"x-request-id", rid.encode())]}
            await send(msg)

        try:
            await self.app(scope, receive_counted, send_with_id)
        finally:
            route = _template(scope)
            seconds = time.perf_counter() - t0
            method = scope.get("method", "?")
            self.metrics.observe(method, route, status, seconds, body if method in ("POST", "PUT", "PATCH") else 0)
            if self.log_requests:
                log.info("request", extra={"fields": {"method": method, "route": route, "status": status,
                                                      "ms": round(1000 * seconds, 1), "body_bytes": body}})
            logs.end(ctx)


def install_observe(app: FastAPI, settings) -> None:
    """Request ids, request logs (JSON logs), metrics and the ``/metrics`` route."""
    app.state.viewers = ViewerTracker()
    app.state.metrics = Metrics(app)

    @app.get("/metrics", include_in_schema=False)
    def metrics(request: Request):
        """Prometheus metrics (Bearer KINEGRAPH_METRICS_TOKEN)."""
        from prometheus_client import CONTENT_TYPE_LATEST, generate_latest

        want = settings.metrics_token
        if want is None:
            return JSONResponse({"detail": "metrics are off on this server; set KINEGRAPH_METRICS_TOKEN"}, 404)
        scheme, _, got = request.headers.get("authorization", "").partition(" ")
        if scheme.lower() != "bearer" or not hmac.compare_digest(got.strip().encode(), want.get_secret_value().encode()):
            return JSONResponse({"detail": "metrics need Authorization: Bearer <KINEGRAPH_METRICS_TOKEN>"}, 401,
                                headers={"WWW-Authenticate": "Bearer"})
        return Response(generate_latest(app.state.metrics.registry), media_type=CONTENT_TYPE_LATEST,
                        headers={"Cache-Control": "no-store"})

    app.add_middleware(ObserveMiddleware, metrics=app.state.metrics, log_requests=settings.log_format == "json")


def track_viewer(request: Request, share_id: str) -> None:
    """Count the caller as an active viewer of share ``share_id`` (public routes)."""
    tracker = getattr(request.app.state, "viewers", None)
    if tracker is not None:
        tracker.seen(share_id, request)
