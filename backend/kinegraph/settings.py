"""Server settings: one pydantic-settings class read from ``KINEGRAPH_*`` environment variables.

``get_settings()`` is the cached FastAPI dependency; tests override it (or pass a ``Settings``
to ``create_app``). Settings are validated when the server starts: outside development the
class refuses insecure defaults (wildcard CORS, short admin tokens, an unset public URL).
"""

from __future__ import annotations

import socket
from functools import lru_cache
from pathlib import Path
from typing import Literal

from pydantic import Field, SecretStr, ValidationError, field_validator, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

#: The repository root when running from a checkout (backend/kinegraph/settings.py -> ../../..).
_REPO = Path(__file__).resolve().parents[2]


def lan_address() -> str:
    """This machine's address on the local network (the one a tablet can reach), or 127.0.0.1."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        # UDP connect sends nothing; it only picks the interface of the default route.
        s.connect(("10.255.255.255", 1))
        return s.getsockname()[0]
    except OSError:
        return "127.0.0.1"
    finally:
        s.close()


class Settings(BaseSettings):
    """Everything the server needs to know, from ``KINEGRAPH_<FIELD>`` environment variables."""

    model_config = SettingsConfigDict(env_prefix="KINEGRAPH_", extra="ignore")

    env: Literal["development", "production"] = "development"  # production refuses insecure defaults
    data_dir: Path = Path("data")  # root of the default database file and blob folder
    database_url: str = ""  # SQLAlchemy URL; empty -> sqlite file in data_dir
    blob_dir: Path | None = None  # blob folder; None -> data_dir/blobs
    # Object storage (backend/docs/deployment.md): s3://bucket/prefix puts every blob in a bucket (no shared disk);
    # empty keeps the folder blob_dir. Credentials: boto3's usual AWS_* environment variables, never a setting.
    blob_url: str = ""  # "" or file:// -> the folder blob_dir; s3://bucket/prefix -> an S3-compatible store
    s3_endpoint_url: str = ""  # e.g. http://minio:9000; empty -> AWS (or boto3's AWS_ENDPOINT_URL)
    s3_region: str = ""  # empty -> boto3's AWS_DEFAULT_REGION / profile
    s3_addressing_style: Literal["auto", "path", "virtual"] = "auto"  # auto: path-style when an endpoint is set
    s3_multipart_bytes: int = Field(16 * 1024 * 1024, ge=5 * 1024 * 1024)  # objects above this go up (and down) in parts of this size
    blob_presigned_redirects: bool = False  # public package files: 307 to a presigned bucket URL instead of through the API
    blob_presign_seconds: int = Field(300, ge=10, le=7 * 24 * 3600)  # lifetime of a presigned URL
    scratch_dir: Path | None = None  # local temporary files (uploads in flight, job downloads); None -> data_dir/tmp
    # Health, metrics and logs
    metrics_token: SecretStr | None = None  # GET /metrics needs "Authorization: Bearer <this>"; unset -> /metrics is off (404)
    log_format: Literal["text", "json"] = "text"  # json: one JSON object a line with request id, job id, token name
    worker_seen_seconds: float = Field(60.0, gt=0)  # /readyz wants a job worker heard from within this
    job_runner: Literal["inprocess", "celery"] = "inprocess"  # where build jobs run
    job_workers: int = Field(1, ge=1, le=64)  # process-pool size of the in-process runner
    job_lease_seconds: float = Field(30.0, gt=0)  # a running job whose lease lapses is re-queued
    job_max_attempts: int = Field(3, ge=1)  # a job failing this often (crashes included) stays failed
    redis_url: str = "redis://127.0.0.1:6379/0"  # Celery broker/backend when job_runner=celery
    host: str = "127.0.0.1"  # bind address of `kinegraph serve` (0.0.0.0 to reach tablets)
    port: int = Field(8000, ge=1, le=65535)  # bind port of `kinegraph serve`
    keep_alive_seconds: int = Field(20, ge=1, le=600)  # idle keep-alive connections are closed after this
    public_base_url: str = ""  # base of share links; empty -> http://<LAN address>:<port>
    cors_origins: list[str] = []  # origins allowed by CORS ("*" only in development)
    max_upload_bytes: int = Field(512 * 1024 * 1024, gt=0)  # largest request body accepted
    max_chunk_frames: int = Field(3_600, gt=0)  # frames per capture chunk (wire-format.md)
    max_chunk_points: int = Field(2_000_000, gt=0)  # cloud points per capture chunk
    capture_finish_inline_bytes: int = Field(32 * 1024 * 1024, ge=0)  # larger captures finish in a job (202)
    keep_capture_chunks: bool = False  # keep a finished capture's chunk files (default: removed once verified)
    stream_token_recheck_seconds: float = Field(5.0, gt=0)  # event streams end this soon after their token is revoked
    # A body for skeleton-only takes (backend/docs/actor.md, "On the server"): an upload without a cloud
    # gets the synthetic actor's cloud from a render_body job unless the upload says synthetic_body=false.
    synthetic_body_default: bool = True  # what an upload that does not say synthetic_body= asks for
    synthetic_body_points: int = Field(10_000, ge=100, le=100_000)  # points per frame of a synthetic body
    # Input-size limits (backend/docs/limits.md says why each default was chosen).
    max_chunk_bytes: int = Field(64 * 1024 * 1024, gt=0)  # largest capture chunk body (a full chunk is ~32 MB raw)
    max_chunks_per_capture: int = Field(10_000, gt=0)  # sequence numbers 0..N-1 (2 h of one-second chunks + margin)
    max_decode_bytes: int = Field(768 * 1024 * 1024, gt=0)  # memory one request may decode a file into
    max_json_frames: int = Field(3_600, gt=0)  # frames per JSON frame download (more: pages, Link rel=next)
    max_points_per_request: int = Field(2_000_000, gt=0)  # cloud points per npz frame download
    max_json_points: int = Field(200_000, gt=0)  # cloud points per JSON frame download (~12 MB of text)
    body_read_timeout_s: float = Field(30.0, gt=0)  # longest wait for the next piece of a request body (408)
    admin_token: SecretStr | None = None  # presets the admin token instead of generating one
    viewer_dir: Path = _REPO / "viewer"  # tablet viewer app served under /v/
    frontend_dir: Path = _REPO / "frontend"  # editor app served at /
    migrate_on_start: bool = True  # run `alembic upgrade head` when the app starts
    start_runner: bool = True  # start the in-process job dispatcher with the app

    @field_validator("admin_token", "blob_dir", "scratch_dir", "metrics_token", mode="before")
    @classmethod
    def _empty_is_unset(cls, v):
        return None if v == "" else v

    @model_validator(mode="after")
    def _check(self) -> "Settings":
        if not self.database_url:
            self.database_url = f"sqlite:///{(self.data_dir / 'kinegraph.db').resolve()}"
        if self.blob_dir is None:
            self.blob_dir = self.data_dir / "blobs"
        if self.scratch_dir is None:
            self.scratch_dir = self.data_dir / "tmp"
        if self.blob_url.startswith("file://"):
            self.blob_dir, self.blob_url = Path(self.blob_url[len("file://"):]), ""
        elif self.blob_url:
            if not self.blob_url.startswith("s3://") or not self.blob_url[5:].split("/", 1)[0]:
                raise ValueError("KINEGRAPH_BLOB_URL must be empty, file:///folder or s3://bucket/prefix")
        if self.metrics_token is not None and len(self.metrics_token.get_secret_value()) < 16:
            raise ValueError("KINEGRAPH_METRICS_TOKEN must be at least 16 characters")
        if not self.public_base_url:
            self.public_base_url = f"http://{lan_address()}:{self.port}"
        self.public_base_url = self.public_base_url.rstrip("/")
        if not self.public_base_url.startswith(("http://", "https://")):
            raise ValueError(f"public_base_url must start with http:// or https://, got {self.public_base_url!r}")
        if self.admin_token is not None and len(self.admin_token.get_secret_value()) < 24:
            raise ValueError("KINEGRAPH_ADMIN_TOKEN must be at least 24 characters; generate one with "
                             "`python -c 'import secrets; print(secrets.token_urlsafe(32))'`")
        if self.env != "development":
            if "*" in self.cors_origins:
                raise ValueError("KINEGRAPH_CORS_ORIGINS='*' is only allowed with KINEGRAPH_ENV=development; "
                                 "list the editor's origins instead")
            if self.host in ("0.0.0.0", "::") and self.public_base_url.startswith("http://127."):
                raise ValueError("serving the network with a loopback public_base_url makes share links "
                                 "unreachable; set KINEGRAPH_PUBLIC_BASE_URL")
        return self

    @property
    def uses_bucket(self) -> bool:
        return self.blob_url.startswith("s3://")

    @property
    def is_sqlite(self) -> bool:
        return self.database_url.startswith("sqlite")

    def share_url(self, token: str) -> str:
        """The viewer URL of a share token."""
        return f"{self.public_base_url}/v/{token}"


class SettingsError(ValueError):
    """Settings that cannot start the server; the message names each bad field (never its value)."""


def load_settings(**overrides) -> Settings:
    """``Settings(**overrides)`` with errors reduced to field names and reasons.

    pydantic's own message repeats the input values, which may include the admin token.
    """
    try:
        return Settings(**overrides)
    except ValidationError as exc:
        lines = []
        for e in exc.errors():
            field = ".".join(str(p) for p in e.get("loc", ())) or "settings"
            msg = str(e.get("msg", "invalid")).removeprefix("Value error, ")
            lines.append(f"{field}: {msg}" if field != "settings" else msg)
        raise SettingsError("invalid settings (KINEGRAPH_* environment): " + "; ".join(lines)) from None


@lru_cache
def get_settings() -> Settings:
    """The process-wide settings (FastAPI dependency; tests override it)."""
    return load_settings()
