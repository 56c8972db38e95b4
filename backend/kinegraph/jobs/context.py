"""What a job function gets: ``JobContext`` (settings, database, blobs) and ``JobHandle``
(progress, heartbeat and cancel checks on its own job row)."""

from __future__ import annotations

import os
import socket
import threading
import time
import uuid
from dataclasses import dataclass, field
from datetime import timedelta

from sqlalchemy import select, update
from sqlalchemy.orm import Session, sessionmaker

from kinegraph.blob_stores import open_blob_store
from kinegraph.blobs import BlobStorage
from kinegraph.db.models import Job, utcnow
from kinegraph.db.session import make_engine, make_session_factory
from kinegraph.jobs.status import JobCancelled, JobStatus, LeaseLost
from kinegraph.settings import Settings


def worker_name() -> str:
    """``host:pid:random`` — unique per process; the pid lets a restart spot its dead jobs."""
    return f"{socket.gethostname()}:{os.getpid()}:{uuid.uuid4().hex[:8]}"


@dataclass
class JobContext:
    """Resources of job functions: settings, a session factory and the blob store."""

    settings: Settings
    session_factory: sessionmaker[Session]
    blobs: BlobStorage
    worker: str = field(default_factory=worker_name)

    @classmethod
    def from_settings(cls, settings: Settings) -> "JobContext":
        engine = make_engine(settings.database_url)
        return cls(settings, make_session_factory(engine), open_blob_store(settings))


def claim(ctx: JobContext, job_id: str) -> bool:
    """Atomically take a queued job for this worker; False when someone else has it or it ended."""
    now = utcnow()
    with ctx.session_factory() as s:
        res = s.execute(
            update(Job)
            .where(Job.id == job_id, Job.status == JobStatus.queued.value)
            .values(status=JobStatus.running.value, worker=ctx.worker, attempts=Job.attempts + 1, started_at=now,
                    lease_until=now + timedelta(seconds=ctx.settings.job_lease_seconds), stage="starting",
                    error=None, error_code=None, error_params=None)
        )
        s.commit()
        return res.rowcount == 1


def own_job_row(s: Session, ctx: JobContext, job_id: str, *, lost: str, discard=None, on_lost=None,
                on_cancel=None) -> Job:
    """The job's row, locked for the final commit, while this worker still holds it running.

    Otherwise rolls back and raises: ``LeaseLost(lost)`` when another worker took the job over
    (``on_lost()`` first: e.g. drop a result only this attempt wrote), ``JobCancelled`` when a cancel
    was asked meanwhile (``on_cancel()`` first). ``discard()`` runs in both cases (drop this
    attempt's result). The one place the four job functions end with.
    """
    row = s.get(Job, job_id, with_for_update=not ctx.settings.is_sqlite)
    if row is None or row.worker != ctx.worker or row.status != JobStatus.running.value:
        s.rollback()
        for f in (discard, on_lost):
            if f is not None:
                f()
        raise LeaseLost(lost)
    if row.cancel_requested:
        s.rollback()
        for f in (discard, on_cancel):
            if f is not None:
                f()
        raise JobCancelled("cancelled on request")
    return row


def mark_succeeded(row: Job) -> None:
    """Set a job row succeeded and done, its lease and worker cleared (the caller commits)."""
    row.status, row.stage, row.fraction = JobStatus.succeeded.value, "done", 1.0
    row.finished_at, row.worker, row.lease_until, row.error = utcnow(), None, None, None


class JobHandle:
    """Progress, cancel and lease of one claimed job.

    A heartbeat thread renews the lease every third of ``job_lease_seconds`` and reads the
    cancel flag; ``progress(stage, fraction)`` is written at most every 0.2 s (always when the
    stage changes); ``check()`` raises ``JobCancelled`` or ``LeaseLost``.
    """

    def __init__(self, ctx: JobContext, job_id: str) -> None:
        self.ctx, self.job_id = ctx, job_id
        self._cancel = threading.Event()
        self._lost = threading.Event()
        self._stop = threading.Event()
        self._last = (None, -1.0, 0.0)
        self._checked = 0.0
        self._thread = threading.Thread(target=self._beat, name=f"lease-{job_id[:8]}", daemon=True)

    def __enter__(self) -> "JobHandle":
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(timeout=5)

    def _beat(self) -> None:
        period = max(0.2, self.ctx.settings.job_lease_seconds / 3)
        while not self._stop.wait(period):
            try:
                self._renew()
            except Exception:  # the database may be busy for a moment; the next beat retries
                continue

    def _renew(self) -> None:
        with self.ctx.session_factory() as s:
            res = s.execute(
                update(Job).where(Job.id == self.job_id, Job.worker == self.ctx.worker,
                                  Job.status == JobStatus.running.value)
                .values(lease_until=utcnow() + timedelta(seconds=self.ctx.settings.job_lease_seconds))
            )
            cancel = s.scalar(select(Job.cancel_requested).where(Job.id == self.job_id))
            s.commit()
        if res.rowcount != 1:
            self._lost.set()
        if cancel:
            self._cancel.set()

    def cancelled(self) -> bool:
        """True once a cancel was requested (the pipeline's ``cancel`` callback).

        Besides the heartbeat, the flag is read from the job row at most every 0.5 s, so a
        cancel takes effect at the core's next check, not at the next heartbeat.
        """
        now = time.monotonic()
        if not self._cancel.is_set() and now - self._checked > 0.5:
            self._checked = now
            try:
                with self.ctx.session_factory() as s:
                    if s.scalar(select(Job.cancel_requested).where(Job.id == self.job_id)):
                        self._cancel.set()
            except Exception:  # a busy database: the heartbeat reads the flag too
                pass
        return self._cancel.is_set() or self._lost.is_set()

    def check(self) -> None:
        if self._lost.is_set():
            raise LeaseLost(f"job {self.job_id} was taken over by another worker")
        if self._cancel.is_set():
            raise JobCancelled("cancelled on request")

    def progress(self, stage: str, fraction: float | None = None) -> None:
        """Record the stage and fraction (0..1) on the job row (throttled)."""
        frac = float(min(max(fraction if fraction is not None else 0.0, 0.0), 1.0))
        last_stage, _last_frac, last_t = self._last
        now = time.monotonic()
        if stage == last_stage and now - last_t < 0.2:
            return
        self._last = (stage, frac, now)
        with self.ctx.session_factory() as s:
            s.execute(update(Job).where(Job.id == self.job_id, Job.worker == self.ctx.worker)
                      .values(stage=str(stage)[:64], fraction=frac))
            s.commit()
        self.cancelled()
        self.check()
