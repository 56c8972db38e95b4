"""Exports of an animation's current version: BVH, GLB, PLY frames, MP4, GIF (backend/docs/exports.md).

``POST /animations/{id}/exports`` checks the request against the version's graph.json (format,
motion, route: a bad one is a 4xx and queues nothing), queues an ``export`` job and answers with
the export (its job: status, stage, fraction). When it has succeeded, ``.../download`` streams the
main file and ``?file=`` the others (the GLB's state-machine JSON, the video's poster).
"""

from __future__ import annotations

import json
import re
from typing import Annotated, Any

from fastapi import APIRouter, Depends, Query
from fastapi.responses import Response
from sqlalchemy import select

from kinegraph.api.animations import AnimationDep, VersionDep
from kinegraph.api.auth import Editor, Reader
from kinegraph.api import blob_files
from kinegraph.api.deps import ApiError, BlobsDep, DbDep, RunnerDep, SettingsDep
from kinegraph.api.schemas import ExportCreate, ExportPublic
from kinegraph.db.models import GraphVersion, Job
from kinegraph.services.store import read_graph_json
from kinegraph.jobs.rows import new_job
from kinegraph.jobs.status import JobStatus

router = APIRouter(prefix="/animations", tags=["exports"])

#: format -> extension of the main file
EXTENSIONS = {"bvh": "bvh", "glb": "glb", "ply": "zip", "mp4": "mp4", "gif": "gif", "webp": "webp"}
MEDIA = {"bvh": "text/plain; charset=us-ascii", "glb": "model/gltf-binary", "zip": "application/zip",
         "mp4": "video/mp4", "gif": "image/gif", "webp": "image/webp", "json": "application/json", "png": "image/png"}
VIDEO = ("mp4", "gif", "webp")
_FILE = re.compile(r"^[A-Za-z0-9_.-]{1,200}$")


def _public(job: Job) -> ExportPublic:
    p = job.payload or {}
    res = p.get("result") if job.status == JobStatus.succeeded.value else None
    url = f"/api/v1/animations/{job.animation_id}/exports/{job.id}/download" if res else None
    return ExportPublic(id=job.id, animation_id=job.animation_id, version_id=p.get("version_id"), format=p.get("format"),
                        motion=p.get("motion"), route=p.get("route"), status=job.status, stage=job.stage,
                        fraction=job.fraction, error=job.error, files=list((res or {}).get("files") or []),
                        download=url, report=res, created_at=job.created_at, finished_at=job.finished_at)


def _check(graph: dict[str, Any], body: ExportCreate) -> None:
    """A request the exporter would refuse, refused now (422) with what to do."""
    from kinegraph.export import FORMATS

    if body.format not in FORMATS:
        raise ApiError(422, code="export.format", params={"format": body.format, "formats": list(FORMATS)})
    ids = [m["id"] for m in graph.get("motions", [])]
    if body.motion is not None and body.route is not None:
        raise ApiError(422, code="export.motion_and_route")
    if body.motion is not None and body.motion not in ids:
        raise ApiError(422, code="export.unknown_motion", params={"id": body.motion, "ids": ids})
    if body.route is not None:
        route = [r.strip() for r in body.route]
        if not route or any(not r for r in route):
            raise ApiError(422, code="export.empty_route")
        unknown = [r for r in route if r not in ids]
        if unknown:
            raise ApiError(422, code="export.unknown_route_motions", params={"unknown": unknown, "ids": ids})
        reach = (graph.get("health") or {}).get("reach") or {}
        for a, b in zip(route, route[1:]):
            if a != b and reach and b not in reach.get(a, []):
                raise ApiError(422, code="export.unreachable", params={"source": a, "target": b})
    if body.format not in VIDEO and (body.width or body.height or body.fps):
        raise ApiError(422, code="export.video_options")


def _filename(anim_name: str, body: ExportCreate) -> str:
    slug = re.sub(r"[^A-Za-z0-9_-]+", "-", anim_name).strip("-")[:60] or "animation"
    what = body.motion or ("-".join(body.route)[:60] if body.route else ("graph" if body.format == "glb" else "tour"))
    return f"{slug}-{what}.{EXTENSIONS[body.format]}"


@router.post("/{animation_id}/exports", response_model=ExportPublic, status_code=202)
def create(_: Editor, anim: AnimationDep, version: VersionDep, body: ExportCreate, db: DbDep, blobs: BlobsDep,
           runner: RunnerDep) -> ExportPublic:
    """Start exporting the current version; follow the export (or its job), then download it."""
    _check(json.loads(read_graph_json(blobs, version)), body)
    options: dict[str, Any] = {"draw": body.draw} if body.format in VIDEO else {}
    if body.width or body.height:
        options["size"] = [body.width or 640, body.height or 480]
    if body.fps:
        options["fps"] = body.fps
    route = [r.strip() for r in body.route] if body.route is not None else None
    job = new_job(db, "export", anim.id, {"version_id": version.id, "format": body.format, "motion": body.motion,
                                          "route": route, "filename": _filename(anim.name, body), "options": options})
    db.commit()
    runner.submit(job.id)
    db.refresh(job)
    return _public(job)


@router.get("/{animation_id}/exports", response_model=list[ExportPublic])
def list_exports(_: Reader, anim: AnimationDep, db: DbDep, limit: int = Query(50, ge=1, le=500)) -> list[ExportPublic]:
    """Exports of this animation, newest first."""
    q = select(Job).where(Job.animation_id == anim.id, Job.kind == "export").order_by(Job.created_at.desc()).limit(limit)
    return [_public(j) for j in db.scalars(q)]


def get_export(anim: AnimationDep, export_id: str, db: DbDep) -> Job:
    job = db.get(Job, export_id)
    if job is None or job.kind != "export" or job.animation_id != anim.id:
        raise ApiError(404, code="export.not_found", params={"id": export_id})
    return job


ExportDep = Annotated[Job, Depends(get_export)]


@router.get("/{animation_id}/exports/{export_id}", response_model=ExportPublic)
def get_one(_: Reader, job: ExportDep) -> ExportPublic:
    """One export: status, stage, fraction, and its files once done."""
    return _public(job)


@router.get("/{animation_id}/exports/{export_id}/download",
            responses={200: {"content": {m: {} for m in sorted(set(MEDIA.values()))}}})
def download(_: Reader, job: ExportDep, db: DbDep, blobs: BlobsDep, settings: SettingsDep,
             file: str | None = Query(None, description="another file of the export (default: the main one)")) -> Response:
    """The export's main file (or ``file``), streamed from storage."""
    from kinegraph.jobs.export import export_prefix

    if job.status != JobStatus.succeeded.value:
        if job.status in (JobStatus.queued.value, JobStatus.running.value):
            raise ApiError(409, code="export.running", params={"status": job.status, "stage": job.stage or "waiting",
                                                                "percent": round(100 * job.fraction)})
        raise ApiError(409, code="export.ended", params={"status": job.status, "error": job.error or "no file"})
    p = job.payload or {}
    version = db.get(GraphVersion, p.get("version_id") or "")
    files = list(((p.get("result") or {}).get("files")) or [])
    name = file if file is not None else p.get("filename")
    if version is None or not name or not _FILE.match(name) or name not in files:
        raise ApiError(404, code="export.no_file", params={"name": name, "files": files})
    return blob_files.download(blobs, settings, f"{export_prefix(version, job.id)}/{name}", filename=name,
                               media_type=MEDIA.get(name.rsplit(".", 1)[-1], "application/octet-stream"),
                               missing="the files of this export are gone (its version was deleted); export again")
