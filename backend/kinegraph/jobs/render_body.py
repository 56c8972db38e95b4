"""The ``render_body`` job: give a skeleton-only motion the synthetic actor's cloud in the background.

Queued by an upload of a take without a cloud (``synthetic_body`` on, the default) or by
``PATCH /motions/{id}`` with ``{"synthetic_body": true}``, with ``payload = {"motion_id"}``; the
motion row names the job in ``body_job_id``. Progress is frames rendered / frames. The body is
written to a fresh blob key and becomes the motion's in one transaction that also checks the
motion is still the one rendered (same blob, body still wanted, this job still its body job):
otherwise the new blob is removed and the motion is left as it is — a rename meanwhile is kept,
a delete or ``synthetic_body: false`` wins. The old skeleton-only blob is removed after the
commit. A motion the actor cannot pose (fewer than the 20 Kinect v1 joints) ends the job
``failed`` with the reason, and the motion stays skeleton-only.
"""

from __future__ import annotations

import io
from typing import Any

import numpy as np

from kinegraph.db.models import Job, MotionRow
from kinegraph.services.store import load_motion, motion_digest
from kinegraph.jobs.context import mark_succeeded, own_job_row
from kinegraph.jobs.status import JobCancelled, JobFailed


def body_key(motion_id: str, job_id: str) -> str:
    """Blob key of a motion with a synthetic body (fresh per job, so the old blob stays valid until the commit)."""
    return f"motions/{motion_id}-body-{job_id[:12]}.npz"


def render_body(run: Any, job_id: str) -> str:
    """Render the synthetic body of the job's motion and store it; returns the motion id."""
    from kinegraph.motion.synth.actor import body_for_skeleton
    from kinegraph.motion.cancel import Cancelled
    from kinegraph.motion.io import save_npz

    ctx = run.ctx
    with ctx.session_factory() as s:
        job = s.get(Job, job_id)
        mid = (job.payload or {}).get("motion_id") if job else None
        if not isinstance(mid, str):
            raise JobFailed("a render_body job needs motion_id in its payload")
        row = s.get(MotionRow, mid)
        if row is None:
            raise JobFailed.coded("body.motion_deleted", id=mid)
        if row.points:
            raise JobFailed.coded("body.has_cloud", name=row.name)
        if not row.synthetic_body or row.body_job_id != job_id:
            raise JobFailed.coded("body.not_wanted", name=row.name)
        s.expunge(row)
    run.progress("loading", 0.0)
    motion = load_motion(ctx.blobs, row)
    v1 = motion.to_kinect_v1()
    if not v1.valid.any():
        raise JobFailed.coded("body.no_skeleton", name=row.name)
    if not v1.joint_present.all():
        from kinegraph.motion.joints import KINECT_V1_NAMES

        raise JobFailed.coded("body.missing_joints", name=row.name,
                              missing=[KINECT_V1_NAMES[i] for i in np.flatnonzero(~v1.joint_present)])

    def progress(done: int, total: int) -> None:
        run.progress("rendering body", 0.02 + 0.9 * done / max(total, 1))

    try:
        bodied = body_for_skeleton(motion, points_per_frame=ctx.settings.synthetic_body_points, seed=0,
                                   progress=progress, cancel=run.cancelled)
    except Cancelled:
        run.handle.check()
        raise JobCancelled("cancelled on request") from None
    run.handle.check()
    run.progress("saving", 0.95)
    buf = io.BytesIO()
    save_npz(bodied, buf)
    data = buf.getvalue()
    key = ctx.blobs.put(body_key(mid, job_id), data)
    with ctx.session_factory() as s:
        job_row = own_job_row(s, ctx, job_id, lost="another worker took over this job; it stores the body",
                              discard=lambda: ctx.blobs.delete(key))
        cur = s.get(MotionRow, mid, with_for_update=not ctx.settings.is_sqlite)
        if cur is None or cur.blob_key != row.blob_key or not cur.synthetic_body or cur.body_job_id != job_id:
            s.rollback()
            ctx.blobs.delete(key)
            raise JobFailed.coded("body.changed")
        old_key = cur.blob_key
        cur.blob_key, cur.size_bytes, cur.sha256 = key, len(data), motion_digest(bodied)
        cur.points, cur.cloud_synthetic = int(bodied.points.shape[0]), True
        mark_succeeded(job_row)
        s.commit()
    ctx.blobs.delete(old_key)
    return mid
