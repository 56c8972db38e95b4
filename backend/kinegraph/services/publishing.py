"""Publishing: a share of an animation's current graph version under an unguessable token.

Called by ``POST /shares`` (api/shares.py) and by ``kinegraph serve --demo`` (commands/serve.py).
"""

from __future__ import annotations

import secrets

from sqlalchemy.orm import Session

from kinegraph.db.models import Animation, Share
from kinegraph.services.errors import ServiceError


def new_share_token() -> str:
    """A fresh 192-bit share token (URL-safe, 32 characters)."""
    return secrets.token_urlsafe(24)


def publish(db: Session, animation_id: str) -> Share:
    """Add (not commit) a share of the animation's current version.

    Raises ``ServiceError`` 422 (``share.unknown_animation``) when there is no such animation and
    409 (``share.not_built``) when it has no version yet.
    """
    anim = db.get(Animation, animation_id)
    if anim is None:
        raise ServiceError(422, code="share.unknown_animation", params={"id": animation_id})
    if not anim.current_version_id:
        raise ServiceError(409, code="share.not_built")
    s = Share(animation_id=anim.id, version_id=anim.current_version_id, token=new_share_token())
    db.add(s)
    return s
