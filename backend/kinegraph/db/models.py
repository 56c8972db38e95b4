"""SQLAlchemy tables of the server (schemas for the API live in ``api.schemas``).

Arrays never live in the database: a motion row points at its ``.npz`` blob, a graph version
at its result folder. The job row is the truth for job state and progress under both runners.
"""

from __future__ import annotations

import uuid
from datetime import datetime, timezone
from typing import Any

from sqlalchemy import JSON, Boolean, DateTime, Float, ForeignKey, Integer, String, Text, UniqueConstraint
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship


def new_id() -> str:
    """A random 32-hex-digit row id."""
    return uuid.uuid4().hex


def utcnow() -> datetime:
    return datetime.now(timezone.utc)


def aware(dt: datetime) -> datetime:
    """``dt`` with UTC attached when the database handed it back naive (SQLite)."""
    return dt if dt.tzinfo is not None else dt.replace(tzinfo=timezone.utc)


class Base(DeclarativeBase):
    type_annotation_map = {dict[str, Any]: JSON, list[Any]: JSON}


class ApiToken(Base):
    """An account token: ``admin`` (everything), ``api`` (scripts: all but tokens), ``agent`` (captures only)."""

    __tablename__ = "api_tokens"
    id: Mapped[str] = mapped_column(String(32), primary_key=True, default=new_id)
    name: Mapped[str] = mapped_column(String(200))
    kind: Mapped[str] = mapped_column(String(16))
    token_hash: Mapped[str] = mapped_column(String(64), unique=True, index=True)
    prefix: Mapped[str] = mapped_column(String(16))
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    last_used_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
    revoked_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)


class MotionRow(Base):
    """One stored motion; its arrays are the blob ``blob_key`` (native npz)."""

    __tablename__ = "motions"
    id: Mapped[str] = mapped_column(String(32), primary_key=True, default=new_id)
    name: Mapped[str] = mapped_column(String(200))
    fps: Mapped[float] = mapped_column(Float)
    frames: Mapped[int] = mapped_column(Integer)
    joints: Mapped[int] = mapped_column(Integer)
    joint_set: Mapped[str] = mapped_column(String(32))
    points: Mapped[int] = mapped_column(Integer, default=0)
    valid_frames: Mapped[int] = mapped_column(Integer, default=0)
    sensor: Mapped[str] = mapped_column(String(64), default="")
    source: Mapped[str] = mapped_column(String(500), default="")
    blob_key: Mapped[str] = mapped_column(String(300))
    sha256: Mapped[str] = mapped_column(String(64))
    size_bytes: Mapped[int] = mapped_column(Integer, default=0)
    # A body for a skeleton-only take: the author wants the synthetic actor's cloud where there is no
    # captured one (``synthetic_body``); the stored cloud is the actor's (``cloud_synthetic``); the
    # ``render_body`` job making it (``body_job_id``, kept after it ends so its error can be read).
    synthetic_body: Mapped[bool] = mapped_column(Boolean, default=False)
    cloud_synthetic: Mapped[bool] = mapped_column(Boolean, default=False)
    body_job_id: Mapped[str | None] = mapped_column(String(32), nullable=True)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)

    @property
    def cloud(self) -> str:
        """``none``, ``captured`` or ``synthetic``: what the motion's cloud is."""
        return "none" if not self.points else "synthetic" if self.cloud_synthetic else "captured"


class Capture(Base):
    """A capture being uploaded chunk by chunk (backend/docs/wire-format.md)."""

    __tablename__ = "captures"
    id: Mapped[str] = mapped_column(String(32), primary_key=True, default=new_id)
    client_capture_id: Mapped[str | None] = mapped_column(String(200), unique=True, nullable=True)
    name: Mapped[str] = mapped_column(String(200))
    fps: Mapped[float] = mapped_column(Float)
    joint_set: Mapped[str] = mapped_column(String(32))
    joint_names: Mapped[list[Any] | None] = mapped_column(JSON, nullable=True)
    n_joints: Mapped[int] = mapped_column(Integer)
    sensor: Mapped[str] = mapped_column(String(64), default="")
    intrinsics: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    status: Mapped[str] = mapped_column(String(16), default="open")
    motion_id: Mapped[str | None] = mapped_column(ForeignKey("motions.id", ondelete="SET NULL"), nullable=True)
    # the job joining a large capture's chunks while status is "finishing" (api/captures.py, finish)
    finish_job_id: Mapped[str | None] = mapped_column(String(32), nullable=True)
    # why the last finish failed (the capture is "open" again then), for the agent and the editor
    finish_error: Mapped[str | None] = mapped_column(Text, nullable=True)
    # the account token that opened the capture: an agent token reaches only its own captures
    # (api/captures.py, get_capture); NULL for captures opened before migration 0004
    owner_token_id: Mapped[str | None] = mapped_column(String(32), nullable=True)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    chunks: Mapped[list["CaptureChunk"]] = relationship(back_populates="capture", cascade="all, delete-orphan",
                                                        order_by="CaptureChunk.seq")


class CaptureChunk(Base):
    """One verified chunk of a capture; its bytes are the blob ``blob_key``."""

    __tablename__ = "capture_chunks"
    capture_id: Mapped[str] = mapped_column(ForeignKey("captures.id", ondelete="CASCADE"), primary_key=True)
    seq: Mapped[int] = mapped_column(Integer, primary_key=True)
    sha256: Mapped[str] = mapped_column(String(64))
    frames: Mapped[int] = mapped_column(Integer)
    points: Mapped[int] = mapped_column(Integer, default=0)
    size_bytes: Mapped[int] = mapped_column(Integer)
    blob_key: Mapped[str] = mapped_column(String(300))
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    capture: Mapped[Capture] = relationship(back_populates="chunks")


class Animation(Base):
    """Motions + a parameter preset and overrides; ``current_version_id`` is what is served."""

    __tablename__ = "animations"
    id: Mapped[str] = mapped_column(String(32), primary_key=True, default=new_id)
    name: Mapped[str] = mapped_column(String(200))
    motion_ids: Mapped[list[Any]] = mapped_column(JSON, default=list)
    preset: Mapped[str] = mapped_column(String(64), default="default")
    overrides: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    # Plain column (no foreign key) to avoid a cycle with graph_versions; set in the same
    # transaction that inserts the version, so it never points at a half-written result.
    current_version_id: Mapped[str | None] = mapped_column(String(32), nullable=True)
    demo: Mapped[bool] = mapped_column(Boolean, default=False)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    updated_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow, onupdate=utcnow)


class GraphVersion(Base):
    """One complete, immutable build or edit result of an animation (blobs under ``blob_prefix``)."""

    __tablename__ = "graph_versions"
    __table_args__ = (UniqueConstraint("animation_id", "number"),)
    id: Mapped[str] = mapped_column(String(32), primary_key=True, default=new_id)
    animation_id: Mapped[str] = mapped_column(ForeignKey("animations.id", ondelete="CASCADE"), index=True)
    number: Mapped[int] = mapped_column(Integer)
    kind: Mapped[str] = mapped_column(String(16))  # "build" or "edit"
    parent_id: Mapped[str | None] = mapped_column(String(32), nullable=True)
    job_id: Mapped[str | None] = mapped_column(String(32), nullable=True)
    blob_prefix: Mapped[str] = mapped_column(String(300))
    has_package: Mapped[bool] = mapped_column(Boolean, default=False)
    quality: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    health: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class Job(Base):
    """A background job; both runners read and write its state here."""

    __tablename__ = "jobs"
    id: Mapped[str] = mapped_column(String(32), primary_key=True, default=new_id)
    kind: Mapped[str] = mapped_column(String(32))  # "build", "resplice", "finish_capture" or "render_body"
    animation_id: Mapped[str | None] = mapped_column(ForeignKey("animations.id", ondelete="CASCADE"), index=True,
                                                     nullable=True)
    payload: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    status: Mapped[str] = mapped_column(String(16), index=True, default="queued")
    stage: Mapped[str] = mapped_column(String(64), default="")
    fraction: Mapped[float] = mapped_column(Float, default=0.0)
    error: Mapped[str | None] = mapped_column(Text, nullable=True)
    # the error as a message code and its parameters (kinegraph.messages), for the editor's languages
    error_code: Mapped[str | None] = mapped_column(String(64), nullable=True)
    error_params: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    cancel_requested: Mapped[bool] = mapped_column(Boolean, default=False)
    worker: Mapped[str | None] = mapped_column(String(200), nullable=True)
    lease_until: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
    result_version_id: Mapped[str | None] = mapped_column(String(32), nullable=True)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    started_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
    finished_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)

    @property
    def motion_id(self) -> str | None:
        """The motion a ``render_body`` or ``finish_capture`` job makes or changes (from its payload)."""
        mid = (self.payload or {}).get("motion_id")
        return mid if isinstance(mid, str) else None


class Share(Base):
    """A published, read-only link to one graph version of one animation."""

    __tablename__ = "shares"
    id: Mapped[str] = mapped_column(String(32), primary_key=True, default=new_id)
    animation_id: Mapped[str] = mapped_column(ForeignKey("animations.id", ondelete="CASCADE"), index=True)
    version_id: Mapped[str] = mapped_column(ForeignKey("graph_versions.id", ondelete="CASCADE"))
    # The token is kept (not only hashed) so the editor can show the link and QR code again;
    # it grants read access to one published animation only.
    token: Mapped[str] = mapped_column(String(64), unique=True, index=True)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    revoked_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)


class Agent(Base):
    """A capture agent at a kiosk PC (kiosk mode): one per agent token, seen by its heartbeats."""

    __tablename__ = "agents"
    id: Mapped[str] = mapped_column(String(32), primary_key=True, default=new_id)
    token_id: Mapped[str] = mapped_column(ForeignKey("api_tokens.id", ondelete="CASCADE"), unique=True)
    name: Mapped[str] = mapped_column(String(200))
    state: Mapped[str] = mapped_column(String(32), default="idle")
    info: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    last_seen_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class AgentCommand(Base):
    """An operator's command to an agent ("start" a take with a name, "stop" it) and its outcome."""

    __tablename__ = "agent_commands"
    id: Mapped[str] = mapped_column(String(32), primary_key=True, default=new_id)
    agent_id: Mapped[str] = mapped_column(ForeignKey("agents.id", ondelete="CASCADE"), index=True)
    action: Mapped[str] = mapped_column(String(16))
    args: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    status: Mapped[str] = mapped_column(String(16), default="pending")  # pending, delivered, done, failed
    result: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    delivered_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
    finished_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
