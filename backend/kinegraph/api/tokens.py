"""Account tokens: list, create (the secret is shown once), revoke; ``/me`` for any token."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends
from sqlalchemy import select

from kinegraph.api.deps import DbDep, get_or_404
from kinegraph.api.auth import Admin, CurrentUser, create_token
from kinegraph.db.models import ApiToken, utcnow
from kinegraph.api.schemas import TokenCreate, TokenCreated, TokenPublic

router = APIRouter(prefix="/tokens", tags=["tokens"])


def get_token_row(token_id: str, db: DbDep) -> ApiToken:
    return get_or_404(db, ApiToken, token_id, "token")


TokenDep = Annotated[ApiToken, Depends(get_token_row)]


@router.get("/me", response_model=TokenPublic)
def whoami(user: CurrentUser, db: DbDep) -> ApiToken:
    """The token this request was made with."""
    return db.get(ApiToken, user.token_id)


@router.get("", response_model=list[TokenPublic])
def list_tokens(_: Admin, db: DbDep) -> list[ApiToken]:
    """All account tokens (secrets are never shown again)."""
    return list(db.scalars(select(ApiToken).order_by(ApiToken.created_at)))


@router.post("", response_model=TokenCreated, status_code=201)
def create(_: Admin, body: TokenCreate, db: DbDep) -> TokenCreated:
    """Create a named API token (scripts) or agent token (capture upload only)."""
    row, secret = create_token(db, body.name, body.kind)
    db.commit()
    return TokenCreated(**TokenPublic.model_validate(row).model_dump(), token=secret)


@router.delete("/{token_id}", status_code=204)
def revoke(user: Admin, row: TokenDep, db: DbDep) -> None:
    """Revoke a token; it stops working at once."""
    if row.id == user.token_id:
        from kinegraph.api.deps import ApiError

        raise ApiError(409, "a token cannot revoke itself; use another admin token")
    row.revoked_at = row.revoked_at or utcnow()
    db.commit()
