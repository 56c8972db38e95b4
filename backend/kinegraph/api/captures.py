"""Captures: the chunked upload of backend/docs/wire-format.md (open, PUT chunks, ask, finish).

The routes; storing a chunk, the gaps and the capture's state moves are ``services.captures``.

Finishing streams the chunks into the motion blob (``services.capture_assembly``): in the request for
small captures, in a ``finish_capture`` job (``jobs/finish_capture.py``) for large ones.
"""

from __future__ import annotations

import hashlib
import re
from pathlib import Path as PathType
from typing import Annotated, Literal

from fastapi import APIRouter, Depends, Header, Path, Query, Request, Response
from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import object_session
from starlette.concurrency import run_in_threadpool
from starlette.requests import ClientDisconnect

from fastapi.responses import JSONResponse

from kinegraph.api.deps import ApiError, BlobsDep, DbDep, RunnerDep, SettingsDep, not_found
from kinegraph.api.auth import CurrentUser, Principal, Reader, Uploader
from kinegraph.services.chunk_cleanup import remove_chunk_files
from kinegraph.services.captures import gaps, move_capture, store_chunk
from kinegraph.services.capture_assembly import assemble_motion, capture_header, chunk_refs, motion_row
from kinegraph.db.models import Capture, Job, new_id
from kinegraph.api.schemas import CaptureCreate, CaptureFinish, CaptureFinished, CaptureFinishing, CapturePublic
from kinegraph.services.store import motion_key
from kinegraph.jobs.rows import new_job
from kinegraph.jobs.status import JobStatus
from kinegraph.motion.joints import get_joint_set

router = APIRouter(prefix="/captures", tags=["captures"])
_HEX64 = re.compile(r"^[0-9a-fA-F]{64}$")


def may_use(user: Principal, c: Capture) -> bool:
    """Whether ``user`` may reach capture ``c``: an agent token only the captures it opened (and those
    opened before captures had owners); admin and api tokens every capture."""
    return user.kind != "agent" or c.owner_token_id in (None, user.token_id)


def get_capture(capture_id: str, db: DbDep, user: CurrentUser) -> Capture:
    """The capture ``capture_id`` (404 when there is none, and for an agent token when another token
    opened it: the same answer either way, so an agent cannot probe for other agents' captures)."""
    c = db.get(Capture, capture_id)
    if c is None or not may_use(user, c):
        if user.kind == "agent":
            raise ApiError(404, f"no capture with id {capture_id!r} opened by this agent token "
                                f"(an agent token reaches only the captures it opened)")
        raise not_found("capture", capture_id)
    return c


CaptureDep = Annotated[Capture, Depends(get_capture)]


def public(c: Capture) -> CapturePublic:
    status, job_id, error = c.status, None, c.finish_error
    if status == "finishing":
        job = _finish_job(c)
        if job is not None and job.status in (JobStatus.failed.value, JobStatus.cancelled.value):
            # the job gave up (its worker crashed too often) or was cancelled: finish may be asked again
            status, error = "open", job.error or f"finishing was {job.status}; finish the capture again"
        else:
            job_id = c.finish_job_id
    received = sorted(ch.seq for ch in c.chunks)
    missing = gaps(received, received[-1] + 1 if received else 0)
    return CapturePublic(
        id=c.id, name=c.name, status=status, fps=c.fps, joint_set=c.joint_set, joints=c.n_joints,
        received=received, missing=missing, missing_count=sum(b - a + 1 for a, b in missing),
        frames=sum(ch.frames for ch in c.chunks), points=sum(ch.points for ch in c.chunks),
        motion_id=c.motion_id, client_capture_id=c.client_capture_id, created_at=c.created_at,
        job_id=job_id, error=error)


def _finish_job(c: Capture) -> Job | None:
    db = object_session(c)
    return db.get(Job, c.finish_job_id) if db is not None and c.finish_job_id else None


@router.post("", response_model=CapturePublic, status_code=201, responses={200: {"model": CapturePublic}})
def open_capture(user: Uploader, body: CaptureCreate, db: DbDep, response: Response) -> CapturePublic:
    """Open a capture; the same ``client_capture_id`` again returns the same capture (200).

    The capture belongs to the token that opened it: another agent token sending the same
    ``client_capture_id`` gets 409, and 404 from the capture's routes (admin and api tokens reach
    every capture).
    """
    if body.client_capture_id:
        old = db.scalar(select(Capture).where(Capture.client_capture_id == body.client_capture_id))
        if old is not None:
            return _reopened(user, old, response)
    names = get_joint_set(body.joint_set, tuple(body.joint_names) if body.joint_names else None).names
    c = Capture(name=body.name, fps=body.fps, joint_set=body.joint_set, joint_names=list(names), n_joints=len(names),
                sensor=body.sensor or "", intrinsics=body.intrinsics.model_dump() if body.intrinsics else None,
                client_capture_id=body.client_capture_id, owner_token_id=user.token_id)
    db.add(c)
    try:
        db.commit()
    except IntegrityError:  # the same client id opened concurrently
        db.rollback()
        return _reopened(user, db.scalar(select(Capture).where(Capture.client_capture_id == body.client_capture_id)),
                         response)
    db.refresh(c)
    return public(c)


def _reopened(user: Principal, old: Capture, response: Response) -> CapturePublic:
    """The answer to opening an existing ``client_capture_id``: the capture again (200) for its
    owner, admin and api tokens; 409 for another agent token (the id is taken; nothing is changed)."""
    if not may_use(user, old):
        raise ApiError(409, f"client_capture_id {old.client_capture_id!r} is already used by a capture another "
                            f"token opened; an agent token resumes only its own captures, so open this take "
                            f"with a new client_capture_id")
    response.status_code = 200
    return public(old)


@router.get("", response_model=list[CapturePublic])
def list_captures(_: Reader, db: DbDep, status: Literal["open", "finishing", "finished"] | None = None,
                  limit: int = Query(50, ge=1, le=500)) -> list[CapturePublic]:
    """Captures, newest first (``status=open`` shows uploads in progress)."""
    q = select(Capture).order_by(Capture.created_at.desc()).limit(limit)
    if status:
        q = q.where(Capture.status == status)
    return [public(c) for c in db.scalars(q)]


@router.get("/{capture_id}", response_model=CapturePublic)
def get_status(_: Uploader, c: CaptureDep) -> CapturePublic:
    """Status of a capture: received chunk numbers, missing ones, frames so far, motion once finished."""
    return public(c)


def _check_digest(digest: str, header: str) -> None:
    """The body's SHA-256 ``digest`` must match the ``X-Chunk-SHA256`` header (400 otherwise)."""
    if not _HEX64.match(header):
        raise ApiError(400, "X-Chunk-SHA256 must be the 64 hex digits of the body's SHA-256")
    if digest != header.lower():
        raise ApiError(400, f"checksum mismatch: the body's SHA-256 is {digest}, the header says {header}; "
                            f"the chunk was damaged in transit, send it again")


@router.put("/{capture_id}/chunks/{seq}", status_code=201, responses={200: {"description": "already stored"},
                                                                      409: {}, 400: {}, 408: {}, 413: {}, 422: {}})
async def put_chunk(_: Uploader, c: CaptureDep, db: DbDep, blobs: BlobsDep, settings: SettingsDep, request: Request,
                    response: Response, seq: int = Path(ge=0, le=1_000_000_000),
                    x_chunk_sha256: str = Header(description="SHA-256 of the body, 64 hex digits")) -> dict:
    """Store chunk ``seq`` (idempotent: the same bytes again is 200; different bytes 409).

    ``seq`` is 0..``max_chunks_per_capture``-1 and the body at most ``max_chunk_bytes``; the
    body is streamed to a temporary file (hashed on the way), never held in memory.
    """
    if seq >= settings.max_chunks_per_capture:
        raise ApiError(422, f"chunk number {seq} is beyond the limit of {settings.max_chunks_per_capture} chunks per "
                            f"capture (0..{settings.max_chunks_per_capture - 1}, KINEGRAPH_MAX_CHUNKS_PER_CAPTURE)")
    if not _HEX64.match(x_chunk_sha256):
        raise ApiError(400, "X-Chunk-SHA256 must be the 64 hex digits of the body's SHA-256")
    declared = request.headers.get("content-length")
    if declared is not None and declared.isdigit() and int(declared) > settings.max_chunk_bytes:
        raise ApiError(413, f"chunk body of {declared} bytes is over the chunk limit of {settings.max_chunk_bytes} "
                            f"bytes (KINEGRAPH_MAX_CHUNK_BYTES); send fewer frames per chunk")
    # End the session's transaction before the body arrives: the connection the capture was read
    # with goes back to the pool instead of being held while a slow client sends (twenty stalled
    # bodies would otherwise hold every pooled connection). The capture is re-read after.
    db.rollback()
    tmp, digest, size = await _spool(request, blobs, settings.max_chunk_bytes)
    try:
        # Parsing and storing a chunk is CPU and disk work: keep it off the event loop so heartbeats,
        # previews and other requests are not stalled while a 10 MB chunk is verified.
        stored, answer = await run_in_threadpool(_store_chunk, c, db, blobs, settings, seq, tmp, size, digest,
                                                 x_chunk_sha256)
    finally:
        tmp.unlink(missing_ok=True)
    if not stored:
        response.status_code = 200
    return answer


async def _spool(request: Request, blobs: BlobsDep, limit: int) -> tuple[PathType, str, int]:
    """Stream the body to a temporary file beside the chunks; returns (file, SHA-256, size).

    413 as soon as it passes ``limit`` (for bodies without a Content-Length); the file is
    removed on any failure (a temporary file a killed server leaves is swept at start-up).
    """
    tmp = blobs.temp_path("captures/chunk")
    h, size = hashlib.sha256(), 0
    try:
        with open(tmp, "wb") as f:
            async for part in request.stream():
                size += len(part)
                if size > limit:
                    raise ApiError(413, f"chunk body is over the chunk limit of {limit} bytes "
                                        f"(KINEGRAPH_MAX_CHUNK_BYTES); send fewer frames per chunk")
                h.update(part)
                f.write(part)
    except ClientDisconnect:
        tmp.unlink(missing_ok=True)
        raise ApiError(400, f"the client went away after {size} bytes of the chunk; send it again") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return tmp, h.hexdigest(), size


def _store_chunk(c, db, blobs, settings, seq: int, tmp: PathType, size: int, digest: str,
                 x_chunk_sha256: str) -> tuple[bool, dict]:
    """Verify and store one spooled chunk; returns (newly stored, answer)."""
    _check_digest(digest, x_chunk_sha256)
    stored = store_chunk(db, blobs, settings, c, seq, tmp, size, digest)
    return stored, {"seq": seq, "sha256": digest, "stored": stored}


def _finished(c: Capture) -> JSONResponse:
    return JSONResponse(CaptureFinished(motion_id=c.motion_id).model_dump(), status_code=200)


def _finishing(c: Capture) -> JSONResponse:
    body = CaptureFinishing(job_id=c.finish_job_id, capture_id=c.id).model_dump()
    return JSONResponse(body, status_code=202, headers={"Location": f"/api/v1/captures/{c.id}"})


def _answer(c: Capture) -> JSONResponse:
    """The answer for a capture another finish request changed meanwhile."""
    if c.status == "finished" and c.motion_id:
        return _finished(c)
    if c.status == "finishing":
        return _finishing(c)
    raise ApiError(409, f"the capture is {c.status} again ({c.finish_error or 'finishing stopped'}); finish it again")


@router.post("/{capture_id}/finish", response_model=CaptureFinished,
             responses={202: {"model": CaptureFinishing}, 409: {}, 422: {}})
def finish(_: Uploader, c: CaptureDep, body: CaptureFinish, db: DbDep, blobs: BlobsDep, settings: SettingsDep,
           runner: RunnerDep) -> Response:
    """Join chunks 0..last_seq into a motion once all arrived (409 with ``missing`` otherwise).

    Captures of at most ``capture_finish_inline_bytes`` of chunks are joined in the request
    (200 ``{"motion_id", "status": "finished"}``); larger ones by a ``finish_capture`` job
    (202 ``{"status": "finishing", "job_id"}``; poll ``GET /captures/{id}`` until "finished").
    Either way the chunks are streamed, never all held in memory. Finishing again returns the
    same motion, or the same job while it runs.
    """
    if c.status == "finished" and c.motion_id:
        return _finished(c)
    if c.status == "finishing":
        job = _finish_job(c)
        if job is not None and job.status not in (JobStatus.failed.value, JobStatus.cancelled.value):
            return _finishing(c)
        # the job gave up (its worker crashed too often) or was cancelled: finish anew
    if body.last_seq >= settings.max_chunks_per_capture:
        raise ApiError(422, f"last_seq {body.last_seq} is beyond the limit of {settings.max_chunks_per_capture} chunks "
                            f"per capture (0..{settings.max_chunks_per_capture - 1}, KINEGRAPH_MAX_CHUNKS_PER_CAPTURE)")
    have = {ch.seq: ch for ch in c.chunks}
    missing = gaps(sorted(have), body.last_seq + 1)
    if missing:
        n = sum(b - a + 1 for a, b in missing)
        raise ApiError(409, f"{n} chunk(s) missing; upload them, then finish again", missing=missing, missing_count=n)
    extra = sorted(s for s in have if s > body.last_seq)
    if extra:
        raise ApiError(409, f"chunks {extra[:20]}{' ...' if len(extra) > 20 else ''} lie beyond last_seq "
                            f"{body.last_seq}; finish with the true last number", missing=[], missing_count=0)
    size = sum(have[i].size_bytes for i in range(body.last_seq + 1))
    if size > settings.capture_finish_inline_bytes:
        return _queue_finish(c, body.last_seq, db, runner)
    return _finish_inline(c, body.last_seq, db, blobs, settings, runner)


def _finish_inline(c: Capture, last_seq: int, db: DbDep, blobs: BlobsDep, settings: SettingsDep,
                   runner=None) -> JSONResponse:
    """Join a small capture's chunks within the request (200); 422 when they do not join.

    A take without a cloud (a skeleton-only source) gets the synthetic actor's body as an upload
    does (``KINEGRAPH_SYNTHETIC_BODY_DEFAULT``): a ``render_body`` job named on the motion.
    """
    header, refs, mid = capture_header(c), chunk_refs(c, last_seq), new_id()
    done = assemble_motion(blobs, refs, header, motion_key(mid), max_frames=settings.max_chunk_frames,
                           max_points=settings.max_chunk_points)
    row = motion_row(mid, header, done)
    db.add(row)
    db.flush()
    body_job = None
    if settings.synthetic_body_default and not row.points and runner is not None:
        row.synthetic_body = True
        body_job = row.body_job_id = new_job(db, "render_body", None, {"motion_id": mid}).id
    if not move_capture(db, c.id, (c.status, c.finish_job_id), status="finished", motion_id=mid, finish_error=None):
        # finished (or queued) concurrently: keep the other one
        db.rollback()
        blobs.delete(done.key)
        db.refresh(c)
        return _answer(c)
    db.commit()
    if body_job:
        runner.submit(body_job)
    remove_chunk_files(blobs, c.id, keep=settings.keep_capture_chunks)  # the motion holds every frame now
    db.refresh(c)
    return _finished(c)


def _queue_finish(c: Capture, last_seq: int, db: DbDep, runner) -> JSONResponse:
    """Queue the ``finish_capture`` job of a large capture and mark it "finishing" (202)."""
    job = new_job(db, "finish_capture", None, {"capture_id": c.id, "last_seq": last_seq, "motion_id": new_id()})
    if not move_capture(db, c.id, (c.status, c.finish_job_id), status="finishing", finish_job_id=job.id,
                        finish_error=None):  # another finish got there first: answer as it did
        db.rollback()
        db.refresh(c)
        return _answer(c)
    db.commit()
    runner.submit(job.id)
    db.expire_all()
    return _answer(db.get(Capture, c.id))
