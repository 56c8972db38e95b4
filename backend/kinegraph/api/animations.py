"""Animations: motions + preset + overrides; builds, graph.json, quality, health, hand edits."""

from __future__ import annotations

import json
from typing import Annotated, Any

from fastapi import APIRouter, Depends, Request
from fastapi.responses import Response
from sqlalchemy import select

from kinegraph.api.deps import ApiError, BlobsDep, DbDep, RunnerDep, get_or_404
from kinegraph.api.packages import graph_file, package_file
from kinegraph.api.auth import Editor, Reader
from kinegraph.db.models import Animation, GraphVersion, MotionRow
from kinegraph.api.schemas import AnimationCreate, AnimationPublic, AnimationUpdate, EditsIn, JobPublic, VersionPublic
from kinegraph.services.store import read_graph_json
from kinegraph.jobs.rows import new_job
from kinegraph.motion.graph.edit_checks import check_edits

router = APIRouter(prefix="/animations", tags=["animations"])


def get_animation(animation_id: str, db: DbDep) -> Animation:
    return get_or_404(db, Animation, animation_id, "animation")


AnimationDep = Annotated[Animation, Depends(get_animation)]


def current_version(anim: AnimationDep, db: DbDep) -> GraphVersion:
    v = db.get(GraphVersion, anim.current_version_id) if anim.current_version_id else None
    if v is None:
        raise ApiError(404, code="animation.not_built")
    return v


VersionDep = Annotated[GraphVersion, Depends(current_version)]


def _check(db: DbDep, motion_ids: list[str] | None, preset_name: str | None, overrides: dict[str, Any] | None) -> None:
    from kinegraph.motion.params import preset, with_overrides

    if motion_ids is not None:
        missing = [m for m in motion_ids if db.get(MotionRow, m) is None]
        if missing:
            raise ApiError(422, code="animation.unknown_motions", params={"ids": missing})
        if len(set(motion_ids)) != len(motion_ids):
            raise ApiError(422, code="animation.motion_twice")
    if preset_name is not None or overrides is not None:
        with_overrides(preset(preset_name or "default"), overrides or {})


@router.post("", response_model=AnimationPublic, status_code=201)
def create(_: Editor, body: AnimationCreate, db: DbDep) -> Animation:
    """Create an animation from motions, a parameter preset and overrides."""
    _check(db, body.motion_ids, body.preset, body.overrides)
    a = Animation(name=body.name, motion_ids=body.motion_ids, preset=body.preset, overrides=body.overrides)
    db.add(a)
    db.commit()
    return a


@router.get("", response_model=list[AnimationPublic])
def list_animations(_: Reader, db: DbDep) -> list[Animation]:
    """All animations, newest first."""
    return list(db.scalars(select(Animation).order_by(Animation.created_at.desc())))


@router.get("/{animation_id}", response_model=AnimationPublic)
def get_one(_: Reader, anim: AnimationDep) -> Animation:
    """One animation."""
    return anim


@router.patch("/{animation_id}", response_model=AnimationPublic)
def change(_: Editor, anim: AnimationDep, body: AnimationUpdate, db: DbDep) -> Animation:
    """Rename, change motions, preset or overrides (takes effect at the next build)."""
    _check(db, body.motion_ids, body.preset or anim.preset, anim.overrides if body.overrides is None else body.overrides)
    for k, v in body.model_dump(exclude_unset=True).items():
        if v is not None:
            setattr(anim, k, v)
    db.commit()
    return anim


@router.delete("/{animation_id}", status_code=204)
def delete(_: Editor, anim: AnimationDep, db: DbDep, blobs: BlobsDep) -> None:
    """Delete an animation, its versions and shares."""
    prefixes = [v.blob_prefix for v in db.scalars(select(GraphVersion).where(GraphVersion.animation_id == anim.id))]
    db.delete(anim)
    db.commit()
    for p in prefixes:
        blobs.delete(p)


@router.post("/{animation_id}/build", response_model=JobPublic, status_code=202)
def build(_: Editor, anim: AnimationDep, db: DbDep, runner: RunnerDep) -> Any:
    """Start building the motion graph; follow the returned job."""
    job = new_job(db, "build", anim.id)
    db.commit()
    runner.submit(job.id)
    db.refresh(job)
    return job


@router.get("/{animation_id}/versions", response_model=list[VersionPublic])
def versions(_: Reader, anim: AnimationDep, db: DbDep) -> list[GraphVersion]:
    """Built and edited versions, newest first."""
    return list(db.scalars(select(GraphVersion).where(GraphVersion.animation_id == anim.id)
                           .order_by(GraphVersion.number.desc())))


@router.get("/{animation_id}/graph", responses={200: {"content": {"application/json": {}}}})
def graph(_: Reader, request: Request, version: VersionDep, blobs: BlobsDep) -> Response:
    """graph.json of the current version (DESIGN.md section 3)."""
    return graph_file(request, blobs, version, "no-cache")


@router.get("/{animation_id}/quality")
def quality(_: Reader, version: VersionDep) -> dict[str, Any]:
    """Quality figures of the current version (seam jerk, shape gap, fit error, switch latency ...)."""
    return {"version_id": version.id, "quality": version.quality}


@router.get("/{animation_id}/health")
def health(_: Reader, version: VersionDep) -> dict[str, Any]:
    """Graph health of the current version: reachability, dead ends, unreachable motions."""
    return {"version_id": version.id, "health": version.health}


@router.get("/{animation_id}/package/{name}")
def package(_: Reader, request: Request, version: VersionDep, blobs: BlobsDep, name: str) -> Response:
    """A file of the current version's viewer package (the editor's previews)."""
    return package_file(request, blobs, version, name, cache="private, no-cache")


def _check_edits(graph: dict[str, Any], edits: EditsIn) -> None:
    """The core's frame checks of hand edits (ValueError/TypeError -> 422), before a job is queued."""
    frames = {m["id"]: int(m["frames"]) for m in graph.get("motions", [])}
    n = int(((graph.get("params") or {}).get("splice") or {}).get("n", 0))
    check_edits(frames, n, loops=edits.loops, transitions=edits.transitions)


@router.post("/{animation_id}/edits", response_model=JobPublic, status_code=202)
def edit(_: Editor, anim: AnimationDep, version: VersionDep, body: EditsIn, db: DbDep, blobs: BlobsDep,
         runner: RunnerDep) -> Any:
    """Change loops and transitions by hand; only what changed is re-spliced (a new version)."""
    if body.loops is None and body.transitions is None:
        raise ApiError(422, code="animation.no_edits")
    _check_edits(json.loads(read_graph_json(blobs, version)), body)
    job = new_job(db, "resplice", anim.id, {"base_version_id": version.id, **body.model_dump()})
    db.commit()
    runner.submit(job.id)
    db.refresh(job)
    return job
