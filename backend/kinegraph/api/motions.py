"""Motions: upload files in any format the core reads, list, get, rename, delete, download frames.

The routes; reading an upload and dropping a synthetic body are ``services.motions``.
"""

from __future__ import annotations

import io
import json
import zipfile
from typing import Annotated, Literal
from urllib.parse import urlencode

import numpy as np
from fastapi import APIRouter, Depends, File, Query, UploadFile
from fastapi.responses import Response, StreamingResponse
from sqlalchemy import func, select
from starlette.concurrency import run_in_threadpool

from kinegraph.api.deps import ApiError, BlobsDep, DbDep, RunnerDep, SettingsDep, get_or_404
from kinegraph.api.auth import Editor, Reader
from kinegraph.db.models import Animation, Job, MotionRow
from kinegraph.api.schemas import MotionList, MotionPublic, MotionUpdate
from kinegraph.services.motions import drop_synthetic_cloud, read_upload
from kinegraph.services.store import StoredNpz, store_motion
from kinegraph.jobs.rows import new_job, request_cancel
from kinegraph.jobs.status import TERMINAL, JobStatus

router = APIRouter(prefix="/motions", tags=["motions"])


def get_motion_row(motion_id: str, db: DbDep) -> MotionRow:
    return get_or_404(db, MotionRow, motion_id, "motion")


MotionDep = Annotated[MotionRow, Depends(get_motion_row)]


#: The reader options an upload may set (query parameters), as the OpenAPI page explains them.
READER_OPTIONS = {
    "unit_scale": "length unit of a BVH or Kinect v2 CSV file: a unit (m, dm, cm, mm, inch, ft, cmu) or metres per "
                  "file unit; default: inferred from the skeleton",
    "up": "up axis of a BVH file: y, z, x, -y, -z or -x; default: inferred",
    "body": "NTU / Azure Kinect files with several people: main (the main actor, default), all, or a body number",
    "time_unit": "timestamp unit of a Kinect v2 CSV file: s, ms, us or ticks (100 ns); default: inferred",
}


@router.post("", response_model=list[MotionPublic], status_code=201)
async def upload(_: Editor, db: DbDep, blobs: BlobsDep, settings: SettingsDep, runner: RunnerDep,
                 file: UploadFile = File(description="a motion file: .npz, Kinder-Gator/MSRC-12 CSV, BVH ..."),
                 name: str | None = Query(None, min_length=1, max_length=200,
                                          description="name for a single-clip file"),
                 unit_scale: str | None = Query(None, max_length=40, description=READER_OPTIONS["unit_scale"]),
                 up: str | None = Query(None, max_length=8, description=READER_OPTIONS["up"]),
                 body: str | None = Query(None, max_length=20, description=READER_OPTIONS["body"]),
                 time_unit: str | None = Query(None, max_length=8, description=READER_OPTIONS["time_unit"]),
                 synthetic_body: bool | None = Query(
                     None, description="give a take without a cloud the synthetic actor's body (a render_body job, "
                                       "see body_job_id); default: the server's KINEGRAPH_SYNTHETIC_BODY_DEFAULT "
                                       "(on); change it later with PATCH"),
                 ) -> list[MotionRow]:
    """Upload a motion file (format auto-detected); a multi-clip file gives several motions.

    Reading is bounded by ``max_decode_bytes`` (413 when the file would decode to more); a file
    with no usable frame (no tracked skeleton and no cloud) is refused (422).  Reader options
    (``unit_scale``, ``up``, ``body``, ``time_unit``) override what the reader infers; a bad value,
    or an option the file's format does not take, is refused (422, naming the option) and nothing
    is stored.  Each motion's ``reading`` says what was decided and how.  A motion without a
    cloud gets the synthetic actor's body from a background ``render_body`` job unless
    ``synthetic_body=false``: its ``body_job_id`` names the job, and ``cloud`` becomes
    ``synthetic`` when it is done.
    """
    opts = {k: v for k, v in (("unit_scale", unit_scale), ("up", up), ("body", body), ("time_unit", time_unit)) if v is not None}
    data = await file.read(settings.max_upload_bytes + 1)
    if len(data) > settings.max_upload_bytes:
        raise ApiError(413, code="upload.too_large", params={"limit": settings.max_upload_bytes})
    if not data:
        raise ApiError(422, code="upload.empty")
    # Reading a file is CPU work bounded by the decode budget: off the event loop, so /healthz and
    # other requests are answered meanwhile.
    body = settings.synthetic_body_default if synthetic_body is None else synthetic_body
    rows = await run_in_threadpool(_read_and_store, db, blobs, settings, data, file.filename or "upload", name, opts,
                                   body)
    for row in rows:
        if row.body_job_id:
            runner.submit(row.body_job_id)
    return rows


def _queue_body(db, row: MotionRow) -> None:
    """Queue the ``render_body`` job of a motion without a cloud and name it on the row (not committed)."""
    job = new_job(db, "render_body", None, {"motion_id": row.id})
    row.body_job_id = job.id


def _read_and_store(db, blobs, settings, data: bytes, filename: str, name: str | None, opts: dict,
                    synthetic_body: bool = False) -> list[MotionRow]:
    """Read the uploaded file (``services.motions.read_upload``), store its motions and queue a body
    for each one without a cloud when ``synthetic_body``; commits."""
    from kinegraph.motion.io.units import reading_summary

    motions = read_upload(data, filename, name, opts, settings.max_decode_bytes)
    rows = [store_motion(db, blobs, m) for m in motions]
    for row in rows:
        row.synthetic_body = synthetic_body
        if synthetic_body and not row.points:
            db.flush()
            _queue_body(db, row)
    db.commit()
    for row, m in zip(rows, motions):
        row.reading = reading_summary(m.meta)  # not a column: the answer's account of the reading
    return rows


#: Largest list offset accepted: far beyond any library, and inside the databases' 64-bit integers
#: (SQLite raises OverflowError on larger values: a 500 instead of a 422).
MAX_OFFSET = 10**12


@router.get("", response_model=MotionList)
def list_motions(_: Reader, db: DbDep, offset: int = Query(0, ge=0, le=MAX_OFFSET), limit: int = Query(100, ge=1, le=1000)) -> MotionList:
    """List motions, newest first."""
    rows = db.scalars(select(MotionRow).order_by(MotionRow.created_at.desc()).offset(offset).limit(limit)).all()
    total = db.scalar(select(func.count()).select_from(MotionRow))
    return MotionList(items=[MotionPublic.model_validate(r) for r in rows], total=total)


@router.get("/{motion_id}", response_model=MotionPublic)
def get_motion(_: Reader, row: MotionDep) -> MotionRow:
    """One motion's summary."""
    return row


@router.patch("/{motion_id}", response_model=MotionPublic)
def update(_: Editor, row: MotionDep, body: MotionUpdate, db: DbDep, blobs: BlobsDep, runner: RunnerDep) -> MotionRow:
    """Rename a motion, and/or turn its synthetic body on (a render_body job) or off (the body is removed)."""
    if body.name is None and body.synthetic_body is None:
        raise ApiError(422, code="motion.nothing_to_change")
    if body.name is not None:
        row.name = body.name
    queued = None
    old_key = None
    if body.synthetic_body is True and not row.synthetic_body:
        row.synthetic_body = True
        if not row.points:
            _queue_body(db, row)
            queued = row.body_job_id
    elif body.synthetic_body is True and not row.points:
        job = db.get(Job, row.body_job_id) if row.body_job_id else None
        if job is None or job.status in (JobStatus.failed.value, JobStatus.cancelled.value):
            _queue_body(db, row)  # asked again after a failed or cancelled render: try again
            queued = row.body_job_id
    elif body.synthetic_body is False and row.synthetic_body:
        row.synthetic_body = False
        job = db.get(Job, row.body_job_id) if row.body_job_id else None
        if job is not None and job.status not in TERMINAL:
            request_cancel(db, job)
        if row.cloud_synthetic:
            old_key = drop_synthetic_cloud(row, blobs)
    db.commit()
    if old_key:
        blobs.delete(old_key)
    if queued:
        runner.submit(queued)
    return row


@router.delete("/{motion_id}", status_code=204)
def delete(_: Editor, row: MotionDep, db: DbDep, blobs: BlobsDep) -> None:
    """Delete a motion that no animation uses."""
    users = [a.name for a in db.scalars(select(Animation)) if row.id in (a.motion_ids or [])]
    if users:
        raise ApiError(409, code="motion.in_use", params={"animations": users}, animations=users)
    key = row.blob_key
    job = db.get(Job, row.body_job_id) if row.body_job_id else None
    if job is not None and job.status not in TERMINAL:
        request_cancel(db, job)  # its result would be discarded anyway
    db.delete(row)
    db.commit()
    blobs.delete(key)


@router.get("/{motion_id}/frames", responses={200: {"content": {"application/octet-stream": {}, "application/json": {}}},
                                              413: {}, 422: {}})
def frames(_: Reader, row: MotionDep, blobs: BlobsDep, settings: SettingsDep,
           start: int = Query(0, ge=0), stop: int | None = Query(None, ge=1, description="exclusive; default: end"),
           format: Literal["npz", "json"] = "npz", points: bool = Query(True, description="include the cloud")) -> Response:
    """Frames start..stop-1 as an npz (wire-format arrays) or JSON (skeleton; cloud in JSON only if asked).

    One answer holds at most ``max_json_frames`` frames and ``max_json_points`` cloud points as
    JSON, ``max_points_per_request`` cloud points as npz; a longer range is answered in pages: the answer ends where the limit is
    reached and names the next page in ``Link: <...>; rel="next"`` and
    ``X-Kinegraph-Next-Start`` (JSON also in ``next_start``). Answers are streamed from the
    stored file a block of frames at a time, never built whole in memory.
    """
    stop = row.frames if stop is None else stop
    if not start < stop <= row.frames:
        raise ApiError(422, code="motion.frame_range", params={"start": start, "stop": stop, "frames": row.frames})
    reader = lambda: blobs.open(row.blob_key)  # noqa: E731 - a new reader per use: the answer streams after this returns
    with StoredNpz(reader()) as z:
        cloud = points and "points" in z.members and "point_offsets" in z.members
        offs = z.whole("point_offsets").astype(np.int64) if cloud else None
    nxt = None
    if format == "json" and stop - start > settings.max_json_frames:
        stop = nxt = start + settings.max_json_frames
    cap, cap_name = ((settings.max_json_points, "KINEGRAPH_MAX_JSON_POINTS") if format == "json"
                     else (settings.max_points_per_request, "KINEGRAPH_MAX_POINTS_PER_REQUEST"))
    if offs is not None and int(offs[stop] - offs[start]) > cap:
        last = int(np.searchsorted(offs, offs[start] + cap, side="right")) - 1
        if last <= start:
            raise ApiError(413, f"frame {start} alone holds {int(offs[start + 1] - offs[start])} cloud points, more than "
                                f"the {cap} one {format} answer holds ({cap_name}); ask with points=false"
                                f"{' or format=npz' if format == 'json' else ''}")
        stop = nxt = last
    headers = {}
    if nxt is not None:
        q = urlencode({"start": nxt, "format": format, "points": str(points).lower()})
        headers = {"Link": f'</api/v1/motions/{row.id}/frames?{q}>; rel="next"', "X-Kinegraph-Next-Start": str(nxt)}
    if format == "json":
        head = {"id": row.id, "name": row.name, "fps": row.fps, "start": start, "stop": stop, "next_start": nxt}
        return StreamingResponse(_json_frames(reader, head, start, stop, offs), media_type="application/json",
                                 headers=headers)
    headers["Content-Disposition"] = f'attachment; filename="{row.id}_{start}_{stop}.npz"'
    return StreamingResponse(_npz_frames(reader, row.name, start, stop, offs), media_type="application/octet-stream",
                             headers=headers)


#: frames (skeleton) and points (cloud) per block of a streamed download
_FRAME_BLOCK, _POINT_BLOCK = 512, 65_536
_FRAME_ARRAYS = ("timestamps_us", "joints", "joint_conf", "valid")
_HEADER_ARRAYS = ("kinegraph_format", "fps", "joint_names", "joint_set", "sensor", "source")


def _blocks(z: StoredNpz, name: str, a: int, b: int, step: int):
    for i in range(a, b, step):
        yield z.rows(name, i, min(b, i + step))


def _member_blocks(z: StoredNpz, name: str, start: int, stop: int, offs: np.ndarray | None):
    """Blocks of member ``name`` for frames start..stop-1 (cloud members by point, offsets re-based)."""
    if name == "point_offsets":
        yield z.rows(name, start, stop + 1) - offs[start]
    elif name in ("points", "colors"):
        yield from _blocks(z, name, int(offs[start]), int(offs[stop]), _POINT_BLOCK)
    else:
        yield from _blocks(z, name, start, stop, _FRAME_BLOCK)


def _frame_members(z: StoredNpz, offs: np.ndarray | None) -> list[str]:
    names = [k for k in _FRAME_ARRAYS if k in z.members]
    if offs is not None:
        names += ["points", "point_offsets"] + (["colors"] if "colors" in z.members else [])
    return names


def _json_frames(reader, head: dict, start: int, stop: int, offs: np.ndarray | None):
    """The JSON answer, one block of frames at a time (the same text ``json.dumps`` of the whole gives)."""
    with StoredNpz(reader()) as z:
        yield json.dumps(head, separators=(",", ":"))[:-1]
        for name in _frame_members(z, offs):
            yield f',"{name}":['
            first = True
            for block in _member_blocks(z, name, start, stop, offs):
                if len(block):
                    yield ("" if first else ",") + json.dumps(block.tolist(), separators=(",", ":"))[1:-1]
                    first = False
            yield "]"
        yield "}"


class _Pipe:
    """A write-only sink the zip writer fills and the generator drains (not seekable: the zip
    gets data descriptors, which numpy and the editor's npz.js read)."""

    def __init__(self) -> None:
        self.buf = bytearray()

    def write(self, b) -> int:
        self.buf += b
        return len(b)

    def flush(self) -> None:
        pass

    def take(self) -> bytes:
        out = bytes(self.buf)
        self.buf.clear()
        return out


def _npz_frames(reader, name: str, start: int, stop: int, offs: np.ndarray | None):
    """An uncompressed npz of the frames (a motion file again), streamed member by member."""
    pipe = _Pipe()
    with StoredNpz(reader()) as z, zipfile.ZipFile(pipe, "w", zipfile.ZIP_STORED) as zf:
        for key in _frame_members(z, offs):
            shape, dtype, *_ = z.members[key]
            if key == "point_offsets":
                n = stop - start + 1
            elif key in ("points", "colors"):
                n = int(offs[stop] - offs[start])
            else:
                n = stop - start
            out_shape = (n, *shape[1:])
            hdr = io.BytesIO()
            np.lib.format.write_array_header_1_0(hdr, {"descr": np.lib.format.dtype_to_descr(dtype),
                                                       "fortran_order": False, "shape": out_shape})
            info = zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.file_size = hdr.tell() + int(np.prod(out_shape, dtype=np.int64)) * dtype.itemsize
            with zf.open(info, "w") as f:
                f.write(hdr.getvalue())
                for block in _member_blocks(z, key, start, stop, offs):
                    f.write(np.ascontiguousarray(block.astype(dtype, copy=False)).tobytes())
                    yield pipe.take()
        for key in _HEADER_ARRAYS + ("name",):
            if key == "name":
                arr = np.array(name, dtype=str)
            elif key in z.members:
                arr = z.whole(key)
            else:
                continue
            with zf.open(f"{key}.npy", "w") as f:
                np.lib.format.write_array(f, arr, allow_pickle=False)
        yield pipe.take()
    yield pipe.take()
