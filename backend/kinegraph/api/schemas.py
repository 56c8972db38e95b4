"""Pydantic schemas of the API: ``XCreate`` (request), ``XUpdate`` (partial change), ``XPublic`` (response)."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

Name = Field(min_length=1, max_length=200)


class _Out(BaseModel):
    model_config = ConfigDict(from_attributes=True)


# ---------------------------------------------------------------- tokens
class TokenCreate(BaseModel):
    name: str = Name
    kind: Literal["api", "agent"] = "api"


class TokenPublic(_Out):
    id: str
    name: str
    kind: str
    prefix: str
    created_at: datetime
    last_used_at: datetime | None = None
    revoked_at: datetime | None = None


class TokenCreated(TokenPublic):
    token: str = Field(description="the secret; shown only in this response")


# ---------------------------------------------------------------- motions
class MotionPublic(_Out):
    id: str
    name: str
    fps: float
    frames: int
    joints: int
    joint_set: str
    points: int
    valid_frames: int
    sensor: str
    source: str
    sha256: str
    size_bytes: int
    cloud: Literal["none", "captured", "synthetic"] = Field(
        "none", description="the motion's cloud: none, captured by the sensor, or the synthetic actor's body "
                            "rendered from the skeleton")
    synthetic_body: bool = Field(False, description="a synthetic body is wanted where there is no captured cloud")
    body_job_id: str | None = Field(None, description="the render_body job that makes (or made) the synthetic body")
    created_at: datetime
    reading: dict | None = Field(None, description="upload answers only: how the file was read (unit, up axis, "
                                                   "body, and whether each was inferred or given)")


class MotionUpdate(BaseModel):
    """A rename, and/or turning the synthetic body of a skeleton-only motion on or off."""

    name: str | None = Field(None, min_length=1, max_length=200)
    synthetic_body: bool | None = Field(None, description="true: render the synthetic actor's body for a motion "
                                                          "without a captured cloud (a render_body job); false: "
                                                          "remove a synthetic body (the skeleton stays)")


class MotionList(BaseModel):
    items: list[MotionPublic]
    total: int


# ---------------------------------------------------------------- captures
class Intrinsics(BaseModel):
    fx: float = Field(gt=0, lt=1e5)
    fy: float = Field(gt=0, lt=1e5)
    cx: float = Field(ge=-1e5, lt=1e5)
    cy: float = Field(ge=-1e5, lt=1e5)
    width: int = Field(gt=0, le=100_000)
    height: int = Field(gt=0, le=100_000)


class CaptureCreate(BaseModel):
    name: str = Name
    fps: float = Field(gt=0, le=1000)
    joint_set: str = Field("kinect_v1", min_length=1, max_length=32)
    joint_names: list[str] | None = Field(None, max_length=256)
    sensor: str | None = Field("", max_length=64)
    intrinsics: Intrinsics | None = None
    client_capture_id: str | None = Field(None, min_length=1, max_length=200)


class CapturePublic(BaseModel):
    id: str
    name: str
    status: Literal["open", "finishing", "finished"]
    fps: float
    joint_set: str
    joints: int
    received: list[int]
    # gaps below the highest received number as inclusive [first, last] ranges ([[2, 2], [5, 9]])
    missing: list[tuple[int, int]]
    missing_count: int = 0  # chunks in those ranges
    frames: int
    points: int
    motion_id: str | None
    client_capture_id: str | None
    created_at: datetime
    job_id: str | None = None  # the job joining the chunks while status is "finishing"
    error: str | None = None  # why the last finish failed (status is "open" again)


class CaptureFinish(BaseModel):
    last_seq: int = Field(ge=0, le=1_000_000)


class CaptureFinished(BaseModel):
    motion_id: str
    status: Literal["finished"] = "finished"


class CaptureFinishing(BaseModel):
    """202 answer of finish for a large capture: poll ``GET /captures/{id}`` until "finished"."""

    status: Literal["finishing"] = "finishing"
    job_id: str
    capture_id: str


# ---------------------------------------------------------------- animations
class AnimationCreate(BaseModel):
    name: str = Name
    motion_ids: list[str] = Field(min_length=1, max_length=64)
    preset: str = Field("default", min_length=1, max_length=64)
    overrides: dict[str, Any] = Field(default_factory=dict)


class AnimationUpdate(BaseModel):
    name: str | None = Field(None, min_length=1, max_length=200)
    motion_ids: list[str] | None = Field(None, min_length=1, max_length=64)
    preset: str | None = Field(None, min_length=1, max_length=64)
    overrides: dict[str, Any] | None = None


class AnimationPublic(_Out):
    id: str
    name: str
    motion_ids: list[str]
    preset: str
    overrides: dict[str, Any]
    current_version_id: str | None
    created_at: datetime
    updated_at: datetime


class VersionPublic(_Out):
    id: str
    animation_id: str
    number: int
    kind: str
    parent_id: str | None
    job_id: str | None
    has_package: bool
    created_at: datetime


class EditsIn(BaseModel):
    """Hand edits applied to the current graph and re-spliced.

    ``loops`` maps a motion id of graph.json to ``{"start": s, "end": e}`` or ``null`` (no loop);
    ``transitions`` is the full new transition list (graph.json form) or ``null`` to keep it.
    """

    loops: dict[str, dict[str, int] | None] | None = None
    transitions: list[dict[str, Any]] | None = Field(None, max_length=10_000)


# ---------------------------------------------------------------- jobs
class JobPublic(_Out):
    id: str
    kind: str
    animation_id: str | None
    motion_id: str | None = None
    status: str
    stage: str
    fraction: float
    error: str | None
    error_code: str | None = Field(None, description="the error as a message code (kinegraph.messages) ...")
    error_params: dict[str, Any] | None = Field(None, description="... and its parameters, for the editor's languages")
    attempts: int
    cancel_requested: bool
    result_version_id: str | None
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None


# ---------------------------------------------------------------- shares
class ShareCreate(BaseModel):
    animation_id: str = Field(min_length=1, max_length=64)


class SharePublic(BaseModel):
    id: str
    animation_id: str
    version_id: str
    token: str
    url: str = Field(description="viewer URL to open on a tablet")
    qr_png_url: str
    qr_svg_url: str
    created_at: datetime
    revoked_at: datetime | None


class PublicMotion(BaseModel):
    id: str
    name: str


class PublicAnimation(BaseModel):
    name: str
    version_id: str
    motions: list[PublicMotion]
    manifest_url: str
    graph_url: str


# ---------------------------------------------------------------- kiosk mode (agents)
class AgentHeartbeat(BaseModel):
    name: str = Name
    state: Literal["idle", "recording", "uploading", "error"] = "idle"
    info: dict[str, Any] = Field(default_factory=dict, description="free-form: device, spool backlog, capture id ...")


class AgentPublic(_Out):
    id: str
    name: str
    state: str
    info: dict[str, Any]
    last_seen_at: datetime
    online: bool = False


class CommandCreate(BaseModel):
    action: Literal["start", "stop"]
    name: str | None = Field(None, min_length=1, max_length=200, description="name of the take to start")


class CommandPublic(_Out):
    id: str
    agent_id: str
    action: str
    args: dict[str, Any]
    status: str
    result: dict[str, Any] | None
    created_at: datetime
    delivered_at: datetime | None
    finished_at: datetime | None


class HeartbeatAnswer(BaseModel):
    agent_id: str
    commands: list[CommandPublic]


class CommandResult(BaseModel):
    status: Literal["done", "failed"]
    capture_id: str | None = Field(None, max_length=64)
    error: str | None = Field(None, max_length=2000)


# ---------------------------------------------------------------- exports
class ExportCreate(BaseModel):
    """What to export: a format and either a motion (as stored) or a route (a tour as played)."""

    model_config = ConfigDict(extra="forbid")
    format: str = Field(description="bvh, glb, ply, mp4, gif or webp")
    motion: str | None = Field(None, max_length=64, description="a motion id of the graph, e.g. m1")
    route: list[str] | None = Field(None, max_length=200, description="motion ids to tour, e.g. [\"m1\", \"m2\"]")
    width: int | None = Field(None, ge=64, le=1920, description="video width in pixels (default 640)")
    height: int | None = Field(None, ge=64, le=1080, description="video height in pixels (default 480)")
    fps: float | None = Field(None, gt=0, le=60, description="video frame rate (default: the graph's)")
    draw: Literal["auto", "cloud", "body"] = "auto"


class ExportPublic(BaseModel):
    """An export: its job's state and, once it has succeeded, its files."""

    id: str
    animation_id: str
    version_id: str | None
    format: str | None
    motion: str | None
    route: list[str] | None
    status: str
    stage: str
    fraction: float
    error: str | None
    files: list[str]
    download: str | None
    report: dict[str, Any] | None
    created_at: datetime
    finished_at: datetime | None
