"""Factory helpers of the backend tests: motions, chunks, settings, clients, databases, refusals."""

from __future__ import annotations

import hashlib
import io
import os
import socket
import uuid
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

from kinegraph.motion.types import Motion

ADMIN = "test-admin-token-0123456789abcdef"
PG_BASE = "postgresql+psycopg://postgres@127.0.0.1:5432/test"


class Deferred:
    """A job runner that only records submitted jobs, so a test sees the 202 state and runs them itself."""

    def __init__(self) -> None:
        self.submitted: list[str] = []

    def start(self) -> None:
        pass

    def submit(self, job_id: str) -> None:
        self.submitted.append(job_id)

    def stop(self) -> None:
        pass


def service_up(host: str, port: int) -> bool:
    try:
        with socket.create_connection((host, port), timeout=1):
            return True
    except OSError:
        return False


def need_service(name: str, port: int) -> None:
    """Skip when a local service is down; fail under CI=true."""
    if not service_up("127.0.0.1", port):
        msg = f"{name} is not running on 127.0.0.1:{port}"
        if os.environ.get("CI") == "true":
            pytest.fail(msg)
        pytest.skip(msg)


@contextmanager
def pg_schema():
    """A fresh PostgreSQL schema; yields its SQLAlchemy URL and drops the schema afterwards."""
    import sqlalchemy as sa

    need_service("PostgreSQL", 5432)
    name = f"kg_{uuid.uuid4().hex[:12]}"
    eng = sa.create_engine(PG_BASE, isolation_level="AUTOCOMMIT")
    with eng.connect() as c:
        c.execute(sa.text(f'CREATE SCHEMA "{name}"'))
    try:
        yield f"{PG_BASE}?options=-csearch_path%3D{name}"
    finally:
        with eng.connect() as c:
            c.execute(sa.text(f'DROP SCHEMA "{name}" CASCADE'))
        eng.dispose()


def make_settings(tmp: Path, database_url: str = "", **kw):
    from kinegraph.settings import Settings

    # uploads without a cloud get no synthetic body unless a test asks (test_synthetic_body.py does):
    # rendering one for every uploaded fixture would slow every API test down
    kw.setdefault("synthetic_body_default", False)
    return Settings(data_dir=tmp, database_url=database_url, admin_token=ADMIN, public_base_url="http://kiosk.test:8000",
                    viewer_dir=tmp / "viewer", frontend_dir=tmp / "frontend", **kw)


def auth(token: str = ADMIN) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"}


def swing(frames: int = 120, joints: int = 20, period: float = 40.0, seed: int = 0, cloud: bool = False,
          name: str = "swing", joint_set: str | None = None) -> Motion:
    """A motion whose joints swing sinusoidally (period in frames); optional small clouds."""
    rng = np.random.default_rng(seed)
    base = rng.normal(0, 0.3, (1, joints, 3)).astype(np.float32) + np.array([0, 1, 2.5], np.float32)
    t = np.arange(frames)[:, None, None]
    amp = rng.uniform(0.05, 0.2, (1, joints, 1)).astype(np.float32)
    j = base + amp * np.sin(2 * np.pi * t / period + np.arange(3)).astype(np.float32)
    kw = {}
    if cloud:
        n = rng.integers(20, 40, frames)
        offs = np.concatenate([[0], np.cumsum(n)]).astype(np.int64)
        pts = np.concatenate([j[f, rng.integers(0, joints, k)] + rng.normal(0, 0.02, (k, 3)) for f, k in enumerate(n)])
        kw = dict(points=pts.astype(np.float32), point_offsets=offs,
                  colors=rng.integers(0, 256, (offs[-1], 3)).astype(np.uint8))
    js = joint_set or {20: "kinect_v1", 15: "nite", 25: "kinect_v2"}[joints]
    return Motion.from_joints(j.astype(np.float32), 30.0, name=name, joint_set=js, **kw)


def motion_npz(m: Motion) -> bytes:
    from kinegraph.motion.io import save_npz

    buf = io.BytesIO()
    save_npz(m, buf)
    return buf.getvalue()


def chunk_bytes(m: Motion, start: int, stop: int, **override) -> bytes:
    """Frames start..stop-1 of ``m`` as a wire-format chunk (arrays may be overridden)."""
    arrays = {"timestamps_us": m.timestamps_us[start:stop], "joints": m.joints[start:stop],
              "joint_conf": m.joint_conf[start:stop], "valid": m.valid[start:stop]}
    if m.points is not None:
        a, b = int(m.point_offsets[start]), int(m.point_offsets[stop])
        arrays.update(points=m.points[a:b], point_offsets=m.point_offsets[start:stop + 1] - a)
        if m.colors is not None:
            arrays["colors"] = m.colors[a:b]
    arrays.update(override)
    arrays = {k: v for k, v in arrays.items() if v is not None}
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def open_capture(client, token: str = ADMIN, **kw) -> dict:
    body = {"name": "arm raise", "fps": 30, "joint_set": "kinect_v1", "sensor": "kinect_v1", **kw}
    r = client.post("/api/v1/captures", json=body, headers=auth(token))
    assert r.status_code in (200, 201), r.text
    return r.json()


def put_chunk(client, cid: str, seq: int, data: bytes, token: str = ADMIN, digest: str | None = None):
    return client.put(f"/api/v1/captures/{cid}/chunks/{seq}", content=data,
                      headers={**auth(token), "X-Chunk-SHA256": digest or sha(data),
                               "Content-Type": "application/octet-stream"})


def upload_motion(client, m: Motion, filename: str = "take.npz", token: str = ADMIN) -> dict:
    r = client.post("/api/v1/motions", files={"file": (filename, motion_npz(m), "application/octet-stream")},
                    headers=auth(token))
    assert r.status_code == 201, r.text
    return r.json()[0]


GRAPH = {"format": "kinegraph.graph/1", "fps": 30,
         "motions": [{"id": "m1", "name": "swing", "frames": 120, "loop": {"start": 10, "end": 50, "cost": 0.1}}],
         "transitions": [], "params": {}}


def add_version(app, animation_id: str, graph: dict | None = None, package: dict[str, bytes] | None = None) -> str:
    """Store a graph version directly (no build) and make it current: tests of shares and public routes."""
    import json

    from kinegraph.db.models import Animation, GraphVersion, new_id
    from kinegraph.motion.io.result_store import GRAPH_FILE
    from kinegraph.services.store import RESULT_DIR, version_prefix

    vid = new_id()
    prefix = version_prefix(vid)
    with app.state.blobs.atomic_dir(prefix) as d:  # graph.json where the store keeps it (no arrays: no build)
        (d / RESULT_DIR).mkdir()
        (d / RESULT_DIR / GRAPH_FILE).write_text(json.dumps(graph or GRAPH))
        if package is not None:
            (d / "package").mkdir()
            for k, v in package.items():
                (d / "package" / k).write_bytes(v)
    with app.state.session_factory() as s:
        n = len(s.query(GraphVersion).filter_by(animation_id=animation_id).all()) + 1
        s.add(GraphVersion(id=vid, animation_id=animation_id, number=n, kind="build", blob_prefix=prefix,
                           has_package=package is not None))
        s.get(Animation, animation_id).current_version_id = vid
        s.commit()
    return vid


def make_animation(client, n_motions: int = 1, name: str = "anim") -> dict:
    ids = [upload_motion(client, swing(120, seed=i, name=f"m{i}"))["id"] for i in range(n_motions)]
    r = client.post("/api/v1/animations", json={"name": name, "motion_ids": ids}, headers=auth())
    assert r.status_code == 201, r.text
    return r.json()


def new_token(client, kind: str, name: str = "t") -> str:
    r = client.post("/api/v1/tokens", json={"name": name, "kind": kind}, headers=auth())
    assert r.status_code == 201, r.text
    return r.json()["token"]


def refused(r, status: int, *words: str) -> dict:
    """Assert that answer ``r`` refuses with ``status`` and that its message names the problem: every
    one of ``words`` appears in its ``detail`` (case-insensitive; a schema refusal's list of errors
    is searched as text). Returns the answer's JSON."""
    import json

    assert r.status_code == status, (status, r.status_code, r.text[:2000])
    body = r.json()
    detail = body.get("detail")
    said = (detail if isinstance(detail, str) else json.dumps(detail)).lower()
    missing = [w for w in words if w.lower() not in said]
    assert not missing, f"the {status} answer does not name {missing}: {detail!r}"
    return body
