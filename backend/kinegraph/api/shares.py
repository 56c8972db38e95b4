"""Shares: publish an animation's current graph as an unguessable read-only link with a QR code."""

from __future__ import annotations

import io
from typing import Annotated

import segno
from fastapi import APIRouter, Depends
from fastapi.responses import Response
from sqlalchemy import select

from kinegraph.api.deps import ApiError, DbDep, SettingsDep, get_or_404
from kinegraph.api.auth import Editor, Reader
from kinegraph.db.models import Animation, Share, utcnow
from kinegraph.api.schemas import ShareCreate, SharePublic
from kinegraph.services.publishing import publish
from kinegraph.settings import Settings

router = APIRouter(prefix="/shares", tags=["shares"])


def get_share(share_id: str, db: DbDep) -> Share:
    return get_or_404(db, Share, share_id, "share")


ShareDep = Annotated[Share, Depends(get_share)]


def public(s: Share, settings: Settings) -> SharePublic:
    base = f"/api/v1/shares/{s.id}"
    return SharePublic(id=s.id, animation_id=s.animation_id, version_id=s.version_id, token=s.token,
                       url=settings.share_url(s.token), qr_png_url=f"{base}/qr.png", qr_svg_url=f"{base}/qr.svg",
                       created_at=s.created_at, revoked_at=s.revoked_at)


@router.post("", response_model=SharePublic, status_code=201)
def create(_: Editor, body: ShareCreate, db: DbDep, settings: SettingsDep) -> SharePublic:
    """Publish the animation's current graph: a new share link (token, viewer URL, QR code)."""
    s = publish(db, body.animation_id)
    db.commit()
    return public(s, settings)


@router.get("", response_model=list[SharePublic])
def list_shares(_: Reader, db: DbDep, settings: SettingsDep, animation_id: str | None = None) -> list[SharePublic]:
    """Shares, newest first (revoked ones included, with ``revoked_at``)."""
    q = select(Share).order_by(Share.created_at.desc())
    if animation_id:
        q = q.where(Share.animation_id == animation_id)
    return [public(s, settings) for s in db.scalars(q)]


@router.get("/{share_id}", response_model=SharePublic)
def get_one(_: Reader, share: ShareDep, settings: SettingsDep) -> SharePublic:
    """One share."""
    return public(share, settings)


@router.post("/{share_id}/update", response_model=SharePublic)
def update_to_current(_: Editor, share: ShareDep, db: DbDep, settings: SettingsDep) -> SharePublic:
    """Point the share at the animation's current version (the link stays the same)."""
    if share.revoked_at is not None:
        raise ApiError(409, code="share.revoked_update")
    anim = db.get(Animation, share.animation_id)
    if anim is None or not anim.current_version_id:
        raise ApiError(409, code="share.no_version")
    share.version_id = anim.current_version_id
    db.commit()
    return public(share, settings)


@router.delete("/{share_id}", status_code=204)
def revoke(_: Editor, share: ShareDep, db: DbDep) -> None:
    """Revoke a share: its link answers 410 from now on."""
    share.revoked_at = share.revoked_at or utcnow()
    db.commit()


def _qr(share: Share, settings: Settings):
    if share.revoked_at is not None:
        raise ApiError(410, code="share.revoked")
    return segno.make(settings.share_url(share.token), error="m")


@router.get("/{share_id}/qr.png", responses={200: {"content": {"image/png": {}}}})
def qr_png(_: Reader, share: ShareDep, settings: SettingsDep) -> Response:
    """The viewer URL as a QR code (PNG)."""
    buf = io.BytesIO()
    _qr(share, settings).save(buf, kind="png", scale=8, border=4)
    return Response(buf.getvalue(), media_type="image/png", headers={"Cache-Control": "private, max-age=3600"})


@router.get("/{share_id}/qr.svg", responses={200: {"content": {"image/svg+xml": {}}}})
def qr_svg(_: Reader, share: ShareDep, settings: SettingsDep) -> Response:
    """The viewer URL as a QR code (SVG)."""
    buf = io.BytesIO()
    _qr(share, settings).save(buf, kind="svg", scale=8, border=4, xmldecl=False)
    return Response(buf.getvalue(), media_type="image/svg+xml", headers={"Cache-Control": "private, max-age=3600"})
