"""Public routes of the viewer, reached with a share token only: unknown 404, revoked 410."""

from __future__ import annotations

import json
from typing import Annotated

from fastapi import APIRouter, Depends, Request
from fastapi.responses import Response
from sqlalchemy import select

from kinegraph.api.deps import ApiError, BlobsDep, DbDep
from kinegraph.api.observe import track_viewer
from kinegraph.api.packages import graph_file, package_file
from kinegraph.db.models import Animation, GraphVersion, Share
from kinegraph.api.schemas import PublicAnimation, PublicMotion
from kinegraph.services.store import read_graph_json

router = APIRouter(prefix="/public", tags=["public"])


def get_shared_version(token: str, db: DbDep, request: Request) -> tuple[Share, GraphVersion]:
    share = db.scalar(select(Share).where(Share.token == token)) if 8 <= len(token) <= 64 else None
    if share is None:
        raise ApiError(404, "unknown share link; ask its author for a new one")
    if share.revoked_at is not None:
        raise ApiError(410, "this share link was revoked by its author")
    version = db.get(GraphVersion, share.version_id)
    if version is None:
        raise ApiError(410, "the published animation was deleted")
    track_viewer(request, share.id)
    return share, version


SharedDep = Annotated[tuple[Share, GraphVersion], Depends(get_shared_version)]


@router.get("/{token}", response_model=PublicAnimation)
def shared(token: str, pair: SharedDep, db: DbDep, blobs: BlobsDep, response: Response) -> PublicAnimation:
    """The published animation: name, its motions (graph ids and names), package manifest URL."""
    share, version = pair
    anim = db.get(Animation, share.animation_id)
    graph = json.loads(read_graph_json(blobs, version))
    motions = [PublicMotion(id=str(m.get("id")), name=str(m.get("name", ""))) for m in graph.get("motions", [])]
    response.headers["Cache-Control"] = "no-cache"
    return PublicAnimation(name=anim.name if anim else "", version_id=version.id, motions=motions,
                           manifest_url=f"/api/v1/public/{token}/package/manifest.json",
                           graph_url=f"/api/v1/public/{token}/graph.json")


@router.get("/{token}/graph.json", responses={200: {"content": {"application/json": {}}}})
def shared_graph(pair: SharedDep, request: Request, blobs: BlobsDep) -> Response:
    """graph.json of the published version."""
    return graph_file(request, blobs, pair[1], "no-cache")


@router.get("/{token}/package/{name}")
def shared_package(pair: SharedDep, name: str, request: Request, blobs: BlobsDep) -> Response:
    """A viewer package file of the published version (ETag, gzip; caches revalidate, 304 when unchanged)."""
    return package_file(request, blobs, pair[1], name)
