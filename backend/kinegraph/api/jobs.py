"""Jobs: status with stage and fraction, error text, a server-sent-event stream, cancel."""

from __future__ import annotations

import asyncio
import json
import time
from collections.abc import AsyncIterator
from typing import Annotated, Any

from fastapi import APIRouter, Depends, Query, Request
from fastapi.responses import StreamingResponse
from starlette.concurrency import run_in_threadpool
from sqlalchemy import select

from kinegraph.api.deps import ApiError, DbDep, SettingsDep, get_or_404
from kinegraph.api.auth import Editor, Reader, bearer_token, hash_token
from kinegraph.db.models import ApiToken, Job
from kinegraph.api.schemas import JobPublic
from kinegraph.jobs.rows import request_cancel
from kinegraph.jobs.status import TERMINAL

router = APIRouter(prefix="/jobs", tags=["jobs"])


def get_job(job_id: str, db: DbDep) -> Job:
    return get_or_404(db, Job, job_id, "job")


JobDep = Annotated[Job, Depends(get_job)]


@router.get("", response_model=list[JobPublic])
def list_jobs(_: Reader, db: DbDep, animation_id: str | None = None, status: str | None = None,
              limit: int = Query(50, ge=1, le=500)) -> list[Job]:
    """Jobs, newest first, optionally of one animation or in one status."""
    q = select(Job).order_by(Job.created_at.desc()).limit(limit)
    if animation_id:
        q = q.where(Job.animation_id == animation_id)
    if status:
        q = q.where(Job.status == status)
    return list(db.scalars(q))


@router.get("/{job_id}", response_model=JobPublic)
def get_one(_: Reader, job: JobDep) -> Job:
    """A job's status, stage, fraction and error text."""
    return job


@router.post("/{job_id}/cancel", response_model=JobPublic)
def cancel(_: Editor, job: JobDep, db: DbDep) -> Job:
    """Cancel a job: a queued one at once, a running one at its next progress report."""
    if job.status in TERMINAL:
        raise ApiError(409, code="job.already_ended", params={"status": job.status})
    return request_cancel(db, job)


async def _events(factory: Any, job_id: str, poll: float, max_seconds: float, token_hash: str = "",
                  recheck: float = 5.0) -> AsyncIterator[str]:
    """The event stream of one job; the caller's token (``token_hash``) is checked again every
    ``recheck`` seconds, and the stream ends with an ``error`` event once it is revoked."""
    def load() -> dict | None:
        with factory() as s:
            job = s.get(Job, job_id)
            return JobPublic.model_validate(job).model_dump(mode="json") if job else None

    def token_valid() -> bool:
        with factory() as s:
            row = s.scalar(select(ApiToken).where(ApiToken.token_hash == token_hash))
            return row is not None and row.revoked_at is None

    last, last_sent, t0 = None, time.monotonic(), time.monotonic()
    last_check = t0
    while time.monotonic() - t0 < max_seconds:
        if token_hash and time.monotonic() - last_check >= recheck:
            last_check = time.monotonic()
            if not await run_in_threadpool(token_valid):
                yield ("event: error\ndata: {\"detail\": \"the token of this stream was revoked; "
                       "sign in with a valid token and open the stream again\"}\n\n")
                return
        data = await run_in_threadpool(load)
        if data is None:
            yield "event: error\ndata: {\"detail\": \"job deleted\"}\n\n"
            return
        if data != last:
            last, last_sent = data, time.monotonic()
            yield f"event: job\ndata: {json.dumps(data)}\n\n"
            if data["status"] in TERMINAL:
                return
        elif time.monotonic() - last_sent > 15:
            last_sent = time.monotonic()
            yield ": keep-alive\n\n"
        await asyncio.sleep(poll)


@router.get("/{job_id}/events", responses={200: {"content": {"text/event-stream": {}}}})
def events(_: Reader, job: JobDep, request: Request, settings: SettingsDep) -> StreamingResponse:
    """Server-sent events: one ``job`` event per change of the job, until it ends.

    The token is checked again every ``stream_token_recheck_seconds``: once it is revoked the
    stream sends an ``error`` event and ends.
    """
    token_hash = hash_token(bearer_token(request) or "")
    return StreamingResponse(_events(request.app.state.session_factory, job.id, 0.25, 3600.0, token_hash,
                                     settings.stream_token_recheck_seconds),
                             media_type="text/event-stream", headers={"Cache-Control": "no-cache"})
