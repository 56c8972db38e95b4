"""The ``finish_capture`` job: join a large capture's chunks into its motion in the background.

``POST /captures/{id}/finish`` queues it for captures above ``capture_finish_inline_bytes``
with ``payload = {"capture_id", "last_seq", "motion_id"}`` and marks the capture "finishing".
The motion id is fixed in the payload, so a retried attempt (worker killed, lease lapsed)
writes the same blob key again — ``os.replace`` leaves one complete blob — and the motion row,
the capture's "finished" state and the job's success are committed in one transaction: a
retry never makes a second motion and nothing half-written is ever referenced. Progress is
chunks joined / chunks. Bad chunks (timestamps decreasing across chunks, a cloud in only some
chunks) end the job ``failed`` and put the capture back to "open" with ``finish_error``. Once
the capture is finished its chunk files are removed (``services/chunk_cleanup.py``).
"""

from __future__ import annotations

from typing import Any

from kinegraph.motion.io.chunk_format import ChunkError
from kinegraph.services.chunk_cleanup import remove_chunk_files
from kinegraph.services.captures import move_capture
from kinegraph.services.capture_assembly import assemble_motion, capture_header, chunk_refs, motion_row
from kinegraph.db.models import Capture, Job, MotionRow
from kinegraph.services.store import motion_key
from kinegraph.jobs.context import mark_succeeded, own_job_row
from kinegraph.jobs.status import JobCancelled, JobFailed


def _reopen(run: Any, capture_id: str, job_id: str, error: str | None) -> None:
    """Put a capture this job was finishing back to "open" (with the reason when it failed)."""
    with run.ctx.session_factory() as s:
        move_capture(s, capture_id, ("finishing", job_id), status="open", finish_error=error)
        s.commit()


def finish_capture(run: Any, job_id: str) -> str:
    """Join the chunks of the job's capture into motion ``payload["motion_id"]``; returns the motion id."""
    ctx = run.ctx
    with ctx.session_factory() as s:
        job = s.get(Job, job_id)
        payload = dict(job.payload or {})
        capture_id, last_seq, mid = payload.get("capture_id"), payload.get("last_seq"), payload.get("motion_id")
        if not (isinstance(capture_id, str) and isinstance(last_seq, int) and isinstance(mid, str)):
            raise JobFailed("a finish_capture job needs capture_id, last_seq and motion_id in its payload")
        c = s.get(Capture, capture_id)
        if c is None:
            raise JobFailed(f"capture {capture_id} was deleted before it was finished")
        if c.status != "finishing" or c.finish_job_id != job_id:
            raise JobFailed(f"capture {capture_id} is {c.status} and no longer waits for this job; finish it again")
        try:
            refs = chunk_refs(c, last_seq)
        except ValueError as exc:
            _reopen(run, capture_id, job_id, str(exc))
            raise JobFailed(str(exc)) from None
        header = capture_header(c)
    run.progress("joining chunks", 0.0)

    def progress(done: int, total: int) -> None:
        run.progress("joining chunks", 0.98 * done / total)
        run.handle.check()

    key = motion_key(mid)
    try:
        done = assemble_motion(ctx.blobs, refs, header, key, max_frames=ctx.settings.max_chunk_frames,
                               max_points=ctx.settings.max_chunk_points, progress=progress)
    except ChunkError as exc:
        _reopen(run, capture_id, job_id, exc.detail)
        raise JobFailed(exc.detail) from None
    except JobCancelled:
        _reopen(run, capture_id, job_id, "finishing was cancelled; finish the capture again")
        raise
    run.progress("saving", 0.99)
    with ctx.session_factory() as s:
        # when another worker holds the job now it writes the same key: its blob is left alone
        row = own_job_row(s, ctx, job_id, lost="another worker took over this job; it stores the motion",
                          on_cancel=lambda: (ctx.blobs.delete(key),
                                             _reopen(run, capture_id, job_id, "finishing was cancelled; finish the capture again")))
        if s.get(MotionRow, mid) is None:
            s.add(motion_row(mid, header, done))
            s.flush()
        if not move_capture(s, capture_id, ("finishing", job_id), status="finished", motion_id=mid, finish_error=None):
            s.rollback()
            ctx.blobs.delete(key)
            raise JobFailed(f"capture {capture_id} stopped waiting for this job (deleted or finished otherwise)")
        mark_succeeded(row)
        s.commit()
    remove_chunk_files(ctx.blobs, capture_id, keep=ctx.settings.keep_capture_chunks)  # the motion has them all
    return mid
