"""The job functions: ``build_animation`` and ``resplice_animation``, and ``run_job`` around them.

A job function loads its inputs, calls the pure core and saves the result. Results are
written to a fresh version folder (atomically, ``BlobStore.atomic_dir``) and become visible only
when one transaction inserts the version row, points the animation at it and marks the job
succeeded — so no half-written result is ever served, and a job killed midway leaves nothing
that is referenced.
"""

from __future__ import annotations

import traceback
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Callable

from sqlalchemy import func, select
from sqlalchemy.exc import OperationalError

from kinegraph.db.models import Animation, GraphVersion, Job, MotionRow, new_id
from kinegraph.services.store import load_motion, load_result, write_version
from kinegraph.jobs.context import JobContext, JobHandle, claim, mark_succeeded, own_job_row
from kinegraph.jobs.rows import end_job
from kinegraph.jobs.status import JobCancelled, JobFailed, JobStatus, LeaseLost, RetryJob


@dataclass
class JobRun:
    """A job function's view of its run: the context plus progress and cancel of its row."""

    ctx: JobContext
    handle: JobHandle

    def progress(self, stage: str, fraction: float | None = None) -> None:
        self.handle.progress(stage, fraction)

    def cancelled(self) -> bool:
        return self.handle.cancelled()


#: share of a job's fraction for loading inputs, the core's work, and saving (fractions never go back)
LOAD, CORE, SAVE = 0.05, 0.85, 0.10


def _pipeline_progress(run: JobRun) -> Callable[..., None]:
    def cb(stage: Any, fraction: Any = None, *_: Any) -> None:
        f = 0.0 if fraction is None else min(max(float(fraction), 0.0), 1.0)
        run.progress(str(stage), LOAD + CORE * f)

    return cb


def _load_inputs(run: JobRun, job_id: str) -> tuple[Job, Animation, list[MotionRow]]:
    with run.ctx.session_factory() as s:
        job = s.get(Job, job_id)
        anim = s.get(Animation, job.animation_id) if job and job.animation_id else None
        if anim is None:
            raise JobFailed.coded("job.animation_deleted")
        rows = [s.get(MotionRow, mid) for mid in anim.motion_ids]
        missing = [mid for mid, r in zip(anim.motion_ids, rows) if r is None]
        if missing:
            raise JobFailed.coded("job.motions_deleted", ids=missing)
        s.expunge_all()
        return job, anim, rows


def _save_version(run: JobRun, job: Job, anim: Animation, result: Any, names: list[str], kind: str,
                  parent_id: str | None) -> str:
    """Write ``result`` as a new version and make it current in one transaction."""
    ctx = run.ctx
    vid = new_id()
    graph = result.to_json()  # the stored graph.json's figures, copied to the row for listing
    run.progress("saving", LOAD + CORE)
    package_error = package_reason = None
    try:
        from kinegraph.motion.io.viewer_package import encode_package
    except ImportError:  # the viewer package encoder is optional for building
        encode_package = None

    def package() -> dict[str, bytes] | None:
        nonlocal package_error, package_reason
        if encode_package is None:
            return None
        run.progress("packaging", LOAD + CORE + SAVE / 2)
        try:
            return encode_package(result, names=names)
        except Exception as exc:  # keep the graph; say why the tablet package is missing
            package_reason = f"{type(exc).__name__}: {exc}"
            package_error = f"the viewer package could not be encoded: {package_reason}"
            return None

    prefix = write_version(ctx.blobs, vid, result, package=package, saved=run.handle.check)
    has_package = encode_package is not None and package_error is None
    run.handle.check()
    with ctx.session_factory() as s:
        row = own_job_row(s, ctx, job.id, lost="another worker took over this job; its result is discarded",
                          discard=lambda: ctx.blobs.delete(prefix))
        number = (s.scalar(select(func.max(GraphVersion.number)).where(GraphVersion.animation_id == anim.id)) or 0) + 1
        quality = graph.get("quality") if isinstance(graph.get("quality"), dict) else None
        health = graph.get("health") if isinstance(graph.get("health"), dict) else None
        s.add(GraphVersion(id=vid, animation_id=anim.id, number=number, kind=kind, parent_id=parent_id, job_id=job.id,
                           blob_prefix=prefix, has_package=has_package, quality=quality, health=health))
        a = s.get(Animation, anim.id)
        if a is None:
            s.rollback()
            ctx.blobs.delete(prefix)
            raise JobFailed.coded("job.deleted_during_build")
        a.current_version_id = vid
        mark_succeeded(row)
        row.result_version_id, row.error = vid, package_error
        row.error_code, row.error_params = ("job.package_failed", {"reason": package_reason}) if package_error else (None, None)
        s.commit()
    return vid


@contextmanager
def _cancellable(run: JobRun) -> Iterator[None]:
    """The core's one cancellation exception becomes the job's: ``LeaseLost`` when another
    worker took the job over, else ``JobCancelled`` (the job ends ``cancelled``, stores nothing)."""
    from kinegraph.motion.cancel import Cancelled

    try:
        yield
    except Cancelled:
        run.handle.check()
        raise JobCancelled("cancelled on request") from None


def build_animation(run: JobRun, job_id: str) -> str:
    """Build an animation's motion graph from its motions, preset and overrides; returns the version id."""
    from kinegraph.motion.params import preset, with_overrides
    from kinegraph.motion.pipeline import build_graph

    job, anim, rows = _load_inputs(run, job_id)
    run.progress("loading", 0.0)
    motions = []
    for i, r in enumerate(rows):
        motions.append(load_motion(run.ctx.blobs, r).replace(name=r.name))  # the library's (renamed) name
        run.progress("loading", LOAD * (i + 1) / len(rows))
    params = with_overrides(preset(anim.preset), anim.overrides or {})
    with _cancellable(run):
        result = build_graph(motions, params, progress=_pipeline_progress(run), cancel=run.cancelled)
    run.handle.check()
    return _save_version(run, job, anim, result, [r.name for r in rows], "build", None)


def _with_clouds(result: Any, stored: list[Any]) -> Any:
    """Give a loaded result (skeletons, deformed clouds of its splices) back the captured clouds of
    its stored motions, frame by frame also where the build resampled them
    (``GraphResult.with_captured_clouds``), so changed splices can be deformed anew."""
    if len(stored) != len(result.motions):
        return result
    return result.with_captured_clouds(stored)[0]


def _with_names(result: Any, names: list[str]) -> Any:
    """The result with its motions named as in the library now (the editor renames buttons there)."""
    import dataclasses

    if len(names) != len(result.motions):
        return result
    return dataclasses.replace(result, motions=tuple(m.replace(name=n) for m, n in zip(result.motions, names)))


def resplice_animation(run: JobRun, job_id: str) -> str:
    """Apply hand edits (loops, transitions) to a version and re-splice only what changed."""
    from kinegraph.motion.edits import apply_edits

    job, anim, rows = _load_inputs(run, job_id)
    base_id = job.payload.get("base_version_id")
    with run.ctx.session_factory() as s:
        base = s.get(GraphVersion, base_id) if base_id else None
        if base is None or base.animation_id != anim.id:
            raise JobFailed.coded("job.version_gone")
        s.expunge(base)
    run.progress("loading", 0.0)
    stored = load_result(run.ctx.blobs, base)
    result = _with_clouds(stored, [load_motion(run.ctx.blobs, r) for r in rows])
    result = _with_names(result, [r.name for r in rows])
    edits = {k: job.payload[k] for k in ("loops", "transitions") if job.payload.get(k) is not None}
    run.progress("splicing", LOAD)
    with _cancellable(run):
        new = apply_edits(result, **edits, cancel=run.cancelled)
    run.handle.check()
    return _save_version(run, job, anim, new, [r.name for r in rows], "edit", base.id)


def finish_capture(run: JobRun, job_id: str) -> str:
    """Join a large capture's chunks into its motion (``jobs/finish_capture.py``); returns the motion id."""
    from kinegraph.jobs.finish_capture import finish_capture as job

    return job(run, job_id)


def render_body(run: JobRun, job_id: str) -> str:
    """Render a skeleton-only motion's synthetic body (``jobs/render_body.py``); returns the motion id."""
    from kinegraph.jobs.render_body import render_body as job

    return job(run, job_id)


def export_animation(run: JobRun, job_id: str) -> str:
    """Write a version in another tool's format (``jobs/export.py``); returns the files' blob folder."""
    from kinegraph.jobs.export import export_animation as job

    return job(run, job_id)


#: job kind -> job function
JOB_FUNCTIONS: dict[str, Callable[[JobRun, str], str]] = {
    "build": build_animation,
    "resplice": resplice_animation,
    "finish_capture": finish_capture,
    "render_body": render_body,
    "export": export_animation,
}


def run_job(ctx: JobContext, job_id: str) -> str:
    """Claim job ``job_id`` and run it to an end state; returns the final status.

    Used by both runners and by tests (inline). A job another worker holds, or one that has
    ended, is left alone (``"skipped"``). Every log line of the job carries its id and worker.
    """
    import logging
    import time

    from kinegraph import logs

    with logs.bound(job_id=job_id, worker=ctx.worker):
        t0 = time.monotonic()
        status = _run_job(ctx, job_id)
        if status != "skipped":
            logging.getLogger("kinegraph.jobs").info(
                "job ended %s", status, extra={"fields": {"status": status, "seconds": round(time.monotonic() - t0, 3)}})
        return status


def _run_job(ctx: JobContext, job_id: str) -> str:
    if not claim(ctx, job_id):
        return "skipped"
    with ctx.session_factory() as s:
        kind = s.scalar(select(Job.kind).where(Job.id == job_id))
    fn = JOB_FUNCTIONS.get(kind)
    with JobHandle(ctx, job_id) as handle:
        run = JobRun(ctx, handle)
        try:
            if fn is None:
                raise JobFailed.coded("job.unknown_kind", kind=kind)
            fn(run, job_id)
            return JobStatus.succeeded.value
        except JobCancelled:
            end_job(ctx.session_factory, job_id, ctx.worker, JobStatus.cancelled)
            return JobStatus.cancelled.value
        except LeaseLost:
            return "skipped"
        except (RetryJob, OperationalError) as exc:
            with ctx.session_factory() as s:
                attempts = s.scalar(select(Job.attempts).where(Job.id == job_id)) or 0
            retry = attempts < ctx.settings.job_max_attempts
            end_job(ctx.session_factory, job_id, ctx.worker, JobStatus.failed, f"{exc}", requeue=retry)
            return JobStatus.queued.value if retry else JobStatus.failed.value
        except (JobFailed, ValueError, TypeError) as exc:
            error = str(exc) or type(exc).__name__
            code = getattr(exc, "code", None)
            end_job(ctx.session_factory, job_id, ctx.worker, JobStatus.failed, error, code=code or "job.failed",
                    params=(getattr(exc, "params", None) or {}) if code else {"detail": error})
            return JobStatus.failed.value
        except Exception as exc:  # a bug: record it on the row, never leave the job running
            tb = traceback.format_exc(limit=5)
            end_job(ctx.session_factory, job_id, ctx.worker, JobStatus.failed,
                    f"internal error {type(exc).__name__}: {exc}\n{tb}", code="job.internal",
                    params={"kind": type(exc).__name__, "detail": str(exc)})
            return JobStatus.failed.value


__all__ = ["JobRun", "build_animation", "resplice_animation", "run_job", "JOB_FUNCTIONS"]
