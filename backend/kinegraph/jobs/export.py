"""The ``export`` job: write a graph version in another tool's format (``kinegraph.export``).

``POST /animations/{id}/exports`` queues it with ``payload = {"version_id", "format", "motion",
"route", "filename", "options"}`` after checking the request against the version's graph.json.
The job loads the version's result, puts back the captured clouds of the stored motions (a saved
result holds only the spliced ones), calls the exporter with progress and cancel, and writes the
files into ``<version prefix>/exports/<job id>`` through ``BlobStore.atomic_dir``: a killed or
cancelled job leaves nothing there, a retry writes the folder again, and deleting the animation
deletes its exports with its versions. The job's success and the report (files, frame counts,
figures) are committed in one transaction; the report lives in ``payload["result"]``.
"""

from __future__ import annotations

from typing import Any

from kinegraph.db.models import Animation, GraphVersion, Job, MotionRow
from kinegraph.services.store import load_motion, load_result
from kinegraph.jobs.context import mark_succeeded, own_job_row
from kinegraph.jobs.status import JobCancelled, JobFailed


def export_prefix(version: GraphVersion, job_id: str) -> str:
    """Blob folder of one export's files."""
    return f"{version.blob_prefix}/exports/{job_id}"


def export_animation(run: Any, job_id: str) -> str:
    """Export the job's version in its format; returns the blob folder of the files."""
    from kinegraph.export import export_result
    from kinegraph.export.clip import with_captured_clouds
    from kinegraph.motion.cancel import Cancelled

    ctx = run.ctx
    with ctx.session_factory() as s:
        job = s.get(Job, job_id)
        payload = dict(job.payload or {}) if job else {}
        version = s.get(GraphVersion, payload.get("version_id") or "")
        if version is None or version.animation_id != job.animation_id:
            raise JobFailed("the version this export was asked of no longer exists; ask again")
        anim = s.get(Animation, job.animation_id)
        if anim is None:
            raise JobFailed("the animation of this export was deleted")
        rows = [s.get(MotionRow, mid) for mid in anim.motion_ids]
        s.expunge_all()
    fmt, filename = payload.get("format"), payload.get("filename")
    if not isinstance(fmt, str) or not isinstance(filename, str) or "/" in filename or filename.startswith("."):
        raise JobFailed("an export job needs format and a plain filename in its payload")
    run.progress("loading", 0.0)
    result = load_result(ctx.blobs, version)
    # captured clouds only for the formats that show them (paper-4's are 860 MB in memory)
    wants_clouds = fmt == "ply" or (fmt in ("mp4", "gif", "webp") and (payload.get("options") or {}).get("draw") != "body")
    if wants_clouds and len(rows) == len(result.motions) and all(r is not None for r in rows):
        result, _notes = with_captured_clouds(result, [load_motion(ctx.blobs, r) for r in rows])
    run.handle.check()

    def progress(stage: str, f: float) -> None:
        run.progress(stage, 0.05 + 0.9 * min(max(f, 0.0), 1.0))

    prefix = export_prefix(version, job_id)
    try:
        with ctx.blobs.atomic_dir(prefix) as d:
            report = export_result(result, fmt, d / filename, motion=payload.get("motion"), route=payload.get("route"),
                                   progress=progress, cancel=run.cancelled, options=payload.get("options") or None)
            report["files"] = sorted(p.name for p in d.iterdir() if not p.name.startswith("."))
    except Cancelled:
        run.handle.check()
        raise JobCancelled("cancelled on request") from None
    run.progress("saving", 0.97)
    with ctx.session_factory() as s:
        row = own_job_row(s, ctx, job_id, lost="another worker took over this export; it writes the files",
                          on_cancel=lambda: ctx.blobs.delete(prefix))
        row.payload = {**payload, "result": _jsonable(report)}
        mark_succeeded(row)
        s.commit()
    return prefix


def _jsonable(v: Any) -> Any:
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, float) and v != v:
        return None
    if hasattr(v, "item"):
        return v.item()
    return v
