"""Job-row bookkeeping shared by the API and both runners: create, cancel, finish, recover."""

from __future__ import annotations

import os
import socket
from typing import Any

from sqlalchemy import select, update
from sqlalchemy.orm import Session, sessionmaker

from kinegraph.db.models import Job, utcnow
from kinegraph.jobs.status import TERMINAL, JobStatus


def new_job(db: Session, kind: str, animation_id: str | None, payload: dict[str, Any] | None = None) -> Job:
    """Add (not commit) a queued job row."""
    job = Job(kind=kind, animation_id=animation_id, payload=payload or {}, status=JobStatus.queued.value)
    db.add(job)
    db.flush()
    return job


def request_cancel(db: Session, job: Job) -> Job:
    """Cancel a queued job at once; ask a running one to stop (it ends ``cancelled`` soon)."""
    if job.status in TERMINAL:
        return job
    now = utcnow()
    res = db.execute(update(Job).where(Job.id == job.id, Job.status == JobStatus.queued.value)
                     .values(status=JobStatus.cancelled.value, cancel_requested=True, finished_at=now,
                             stage="cancelled"))
    if res.rowcount == 0:
        db.execute(update(Job).where(Job.id == job.id).values(cancel_requested=True))
    db.commit()
    db.refresh(job)
    return job


def end_job(factory: sessionmaker[Session], job_id: str, worker: str, status: JobStatus, error: str | None = None,
            requeue: bool = False, code: str | None = None, params: dict[str, Any] | None = None) -> None:
    """Record how a claimed job ended (only if this worker still holds it); ``code``/``params``: the
    error as a message code (``kinegraph.messages``)."""
    with factory() as s:
        values: dict[str, Any] = {"worker": None, "lease_until": None, "error_code": code,
                                  "error_params": params if code else None}
        if requeue:
            values.update(status=JobStatus.queued.value, error=error, stage="queued again")
        else:
            values.update(status=status.value, error=error, finished_at=utcnow(),
                          stage=status.value)
        s.execute(update(Job).where(Job.id == job_id, Job.worker == worker, Job.status == JobStatus.running.value)
                  .values(**values))
        s.commit()


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def dead_locally(worker: str | None) -> bool:
    """True when ``worker`` names a process of this host that no longer exists."""
    if not worker:
        return True
    host, _, rest = worker.partition(":")
    pid = rest.partition(":")[0]
    return host == socket.gethostname() and pid.isdigit() and not _pid_alive(int(pid))


def recover_stale(factory: sessionmaker[Session], max_attempts: int) -> list[str]:
    """Re-queue running jobs whose worker died (lease lapsed, or a dead local pid).

    Jobs that already used ``max_attempts`` end ``failed``. Returns the ids queued again, so a
    Celery runner can send them to the queue once more.
    """
    now = utcnow()
    requeued = []
    with factory() as s:
        rows = s.execute(select(Job.id, Job.worker, Job.lease_until, Job.attempts, Job.cancel_requested)
                         .where(Job.status == JobStatus.running.value)).all()
        for jid, worker, lease, attempts, cancel in rows:
            from kinegraph.db.models import aware

            lapsed = lease is None or aware(lease) < now
            if not (lapsed or dead_locally(worker)):
                continue
            if cancel:
                values = dict(status=JobStatus.cancelled.value, finished_at=now, stage="cancelled")
            elif attempts >= max_attempts:
                values = dict(status=JobStatus.failed.value, finished_at=now, stage="failed",
                              error=f"the worker running this job stopped {attempts} time(s); giving up")
            else:
                values = dict(status=JobStatus.queued.value, stage="queued again",
                              error=f"worker {worker} stopped; retrying")
            res = s.execute(update(Job).where(Job.id == jid, Job.status == JobStatus.running.value,
                                              Job.worker == worker).values(worker=None, lease_until=None, **values))
            if res.rowcount == 1 and values["status"] == JobStatus.queued.value:
                requeued.append(jid)
        s.commit()
    return requeued


def stale_queued(factory: sessionmaker[Session], older_than_s: float) -> list[str]:
    """Ids of jobs queued longer than ``older_than_s`` (a message to the queue may have been lost)."""
    from datetime import timedelta

    cutoff = utcnow() - timedelta(seconds=older_than_s)
    with factory() as s:
        return list(s.scalars(select(Job.id).where(Job.status == JobStatus.queued.value, Job.created_at < cutoff)))
