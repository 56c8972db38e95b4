"""The Celery runner on Redis: ``kinegraph worker`` runs this app; tasks call ``run_job``.

The task message carries only the job id; the job row stays the truth. A worker re-queues
jobs of dead workers when it starts and every few seconds after (same rule as the in-process
runner), and sends them again, so a build survives a killed worker.
"""

from __future__ import annotations

import logging
import threading
import time

from celery import Celery
from celery.signals import worker_ready, worker_shutdown

from kinegraph.jobs.context import JobContext
from kinegraph.jobs.functions import run_job
from kinegraph.jobs.heartbeat import QUEUE_KEY, redis_client, seen_workers, start_heartbeat
from kinegraph.jobs.rows import recover_stale, stale_queued
from kinegraph.jobs.status import JobStatus
from kinegraph.settings import Settings, get_settings

log = logging.getLogger(__name__)

TASK = "kinegraph.run_job"


def make_celery(settings: Settings) -> Celery:
    app = Celery("kinegraph", broker=settings.redis_url, backend=None)
    app.conf.update(
        task_acks_late=False,  # the job row, not the broker, decides whether a job runs again
        worker_prefetch_multiplier=1,
        task_default_queue=QUEUE_KEY,
        broker_connection_retry_on_startup=True,
        worker_hijack_root_logger=False,
    )
    return app


celery = make_celery(get_settings())
_CTX: JobContext | None = None
_stop = threading.Event()


def context() -> JobContext:
    global _CTX
    if _CTX is None:
        _CTX = JobContext.from_settings(get_settings())
    return _CTX


@celery.task(name=TASK, ignore_result=True)
def run_job_task(job_id: str) -> str:
    """Run one job (the same function the in-process runner calls)."""
    status = run_job(context(), job_id)
    if status == JobStatus.queued.value:  # a passing failure: try again shortly
        run_job_task.apply_async((job_id,), countdown=1)
    return status


#: job id -> when this worker last sent it again (so a long queue is not flooded with copies)
_resent: dict[str, float] = {}
#: a queued job is sent again when it waited this long, seconds (its message may have been lost)
RESEND_QUEUED_S = 60.0


def _recover_and_resend() -> None:
    ctx = context()
    now = time.monotonic()
    for jid in recover_stale(ctx.session_factory, ctx.settings.job_max_attempts):
        run_job_task.delay(jid)
        _resent[jid] = now
    for jid in stale_queued(ctx.session_factory, RESEND_QUEUED_S):
        if now - _resent.get(jid, -1e9) > RESEND_QUEUED_S:  # duplicates are harmless: claiming is atomic
            run_job_task.delay(jid)
            _resent[jid] = now


def _reaper() -> None:
    period = max(1.0, context().settings.job_lease_seconds / 3)
    while not _stop.wait(period):
        try:
            _recover_and_resend()
        except Exception:
            log.exception("re-queueing stale jobs failed; retrying")


@worker_ready.connect
def _on_ready(**_kw) -> None:
    try:
        _recover_and_resend()
    except Exception:  # e.g. the API has not finished migrating yet: the reaper tries again shortly
        log.exception("re-queueing stale jobs at start failed; the reaper retries")
    threading.Thread(target=_reaper, name="kinegraph-reaper", daemon=True).start()
    s = context().settings
    start_heartbeat(s.redis_url, context().worker, s.worker_seen_seconds, _stop)


@worker_shutdown.connect
def _on_shutdown(**_kw) -> None:
    _stop.set()


class CeleryRunner:
    """The API side of the Celery runner: queued job rows are sent to the broker."""

    def __init__(self, ctx: JobContext) -> None:
        self.ctx = ctx
        self.app = make_celery(ctx.settings)

    def start(self) -> None:
        for jid in recover_stale(self.ctx.session_factory, self.ctx.settings.job_max_attempts):
            self.submit(jid)

    def submit(self, job_id: str) -> None:
        """Send the job to the queue; if the broker is down the row stays queued and a worker sends it later."""
        try:
            self.app.send_task(TASK, args=(job_id,), retry=True,
                               retry_policy={"max_retries": 2, "interval_start": 0, "interval_step": 0.5})
        except Exception as exc:  # noqa: BLE001 - the job row keeps the job; never log the broker URL
            log.warning("could not send job %s to the queue (%s); a worker will pick it up later",
                        job_id, type(exc).__name__)

    def health(self) -> dict:
        """The queue (Redis answers, messages waiting) and the workers seen within ``worker_seen_seconds``."""
        within = self.ctx.settings.worker_seen_seconds
        try:
            r = redis_client(self.ctx.settings.redis_url)
            try:
                r.ping()
                depth = int(r.llen(QUEUE_KEY))
                workers = [w for w in seen_workers(r) if w["age_s"] <= within]
            finally:
                r.close()
        except Exception as exc:  # noqa: BLE001 - reported, never the broker URL
            state = {"ok": False, "error": type(exc).__name__}
            return {"queue": {"kind": "celery", **state}, "workers": {"kind": "celery", **state}}
        return {"queue": {"ok": True, "kind": "celery", "depth": depth},
                "workers": {"ok": bool(workers), "kind": "celery", "within_s": within, "count": len(workers),
                            "seen": [{"name": w["name"], "age_s": w["age_s"]} for w in workers]}}

    def stop(self) -> None:
        self.app.close()
