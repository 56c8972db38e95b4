"""Tokens and the permission dependencies of the API.

Kinds of token (DESIGN.md section 7):

- ``admin`` — created at first start (printed once, stored hashed) or preset by
  ``KINEGRAPH_ADMIN_TOKEN``; may do everything, including managing tokens;
- ``api`` — named tokens for scripts: everything except managing tokens;
- ``agent`` — upload-only tokens of capture agents: the capture routes only;
- share tokens (``shares`` table) — read one published animation through ``/api/v1/public``;
  they are not accepted as account tokens.

Account tokens are stored as SHA-256 hashes; only a short prefix is kept for display. Handlers
ask for permissions with ``RequireScope("edit")`` etc., never by pasting checks.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
from dataclasses import dataclass
from datetime import timedelta
from typing import Annotated

from fastapi import Depends, Request, status
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy import select
from sqlalchemy.orm import Session

from kinegraph import logs
from kinegraph.api.deps import ApiError, DbDep
from kinegraph.db.models import ApiToken, aware, utcnow
from kinegraph.settings import Settings

#: token kind -> scopes it grants
SCOPES: dict[str, frozenset[str]] = {
    "admin": frozenset({"admin", "edit", "read", "capture"}),
    "api": frozenset({"edit", "read", "capture"}),
    "agent": frozenset({"capture"}),
}

TOKEN_PREFIX = "kg_"


def hash_token(token: str) -> str:
    """SHA-256 hex of a token (tokens are random 256-bit strings, so no salt is needed)."""
    return hashlib.sha256(token.encode("utf-8")).hexdigest()


def new_account_token() -> str:
    """A fresh 256-bit account token."""
    return TOKEN_PREFIX + secrets.token_urlsafe(32)


def create_token(db: Session, name: str, kind: str, token: str | None = None) -> tuple[ApiToken, str]:
    """Store a new token of ``kind`` and return its row and its secret."""
    if kind not in SCOPES:
        raise ValueError(f"unknown token kind {kind!r}; use one of {sorted(SCOPES)}")
    secret = token or new_account_token()
    row = ApiToken(name=name, kind=kind, token_hash=hash_token(secret), prefix=secret[:8])
    db.add(row)
    db.flush()
    return row, secret


def ensure_admin(db: Session, settings: Settings) -> str | None:
    """Make sure an admin token exists; return the secret only when one was just generated."""
    if settings.admin_token is not None:
        secret = settings.admin_token.get_secret_value()
        h = hash_token(secret)
        if db.scalar(select(ApiToken).where(ApiToken.token_hash == h)) is None:
            create_token(db, "admin (KINEGRAPH_ADMIN_TOKEN)", "admin", secret)
        return None
    if db.scalar(select(ApiToken).where(ApiToken.kind == "admin", ApiToken.revoked_at.is_(None))) is not None:
        return None
    _row, secret = create_token(db, "admin", "admin")
    return secret


@dataclass(frozen=True)
class Principal:
    """Who is calling: the token's id, name, kind and scopes."""

    token_id: str
    name: str
    kind: str
    scopes: frozenset[str]


def _unauthorized(code: str) -> ApiError:
    return ApiError(status.HTTP_401_UNAUTHORIZED, code=code, headers={"WWW-Authenticate": "Bearer"})


#: the OpenAPI security scheme (the "Authorize" button of /docs); checks are done below
bearer_scheme = HTTPBearer(auto_error=False, description="an account token: admin, api or agent")


def bearer_token(request: Request) -> str | None:
    """The token of an ``Authorization: Bearer <token>`` header, or None."""
    header = request.headers.get("authorization")
    if not header:
        return None
    scheme, _, value = header.partition(" ")
    if scheme.lower() != "bearer" or not value.strip():
        raise _unauthorized("auth.bad_header")
    return value.strip()


def current_principal(request: Request, db: DbDep,
                      _scheme: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer_scheme)] = None) -> Principal:
    """Dependency: the caller of an account route (401 without a valid token)."""
    token = bearer_token(request)
    if token is None:
        raise _unauthorized("auth.needs_token")
    h = hash_token(token)
    row = db.scalar(select(ApiToken).where(ApiToken.token_hash == h))
    if row is None or not hmac.compare_digest(row.token_hash, h) or row.revoked_at is not None:
        raise _unauthorized("auth.unknown_token")
    now = utcnow()
    if row.last_used_at is None or now - aware(row.last_used_at) > timedelta(minutes=1):
        row.last_used_at = now
        db.commit()
    logs.annotate(token=row.name, token_kind=row.kind)  # the name, never the token, in every log line of the request
    return Principal(row.id, row.name, row.kind, SCOPES[row.kind])


CurrentUser = Annotated[Principal, Depends(current_principal)]


def RequireScope(scope: str):  # noqa: N802 - reads like a type in signatures
    """Dependency factory: the caller must hold ``scope`` (403 otherwise)."""

    def check(user: CurrentUser) -> Principal:
        if scope not in user.scopes:
            raise ApiError(status.HTTP_403_FORBIDDEN, code="auth.scope", params={"kind": user.kind, "scope": scope})
        return user

    return Depends(check)


Reader = Annotated[Principal, RequireScope("read")]
Editor = Annotated[Principal, RequireScope("edit")]
Admin = Annotated[Principal, RequireScope("admin")]
Uploader = Annotated[Principal, RequireScope("capture")]
