"""Settings, the blob store and the migrations under the API."""

from __future__ import annotations

import os

import pytest
from pydantic import ValidationError

from kinegraph.blobs import BlobStore
from kinegraph.settings import Settings


def test_settings_come_from_kinegraph_env_and_default_to_embedded(monkeypatch, tmp_path):
    monkeypatch.setenv("KINEGRAPH_JOB_RUNNER", "celery")
    monkeypatch.setenv("KINEGRAPH_PORT", "9123")
    monkeypatch.setenv("KINEGRAPH_ADMIN_TOKEN", "a" * 30)
    s = Settings(data_dir=tmp_path)
    assert s.job_runner == "celery" and s.port == 9123 and s.admin_token.get_secret_value() == "a" * 30
    assert s.database_url == f"sqlite:///{(tmp_path / 'kinegraph.db').resolve()}" and s.blob_dir == tmp_path / "blobs"
    assert s.public_base_url.startswith("http://") and s.public_base_url.endswith(":9123")
    assert (s.max_chunk_frames, s.max_chunk_points) == (3600, 2_000_000)
    assert "a" * 30 not in repr(s)


@pytest.mark.parametrize("kw, words", [
    ({"env": "production", "cors_origins": ["*"]}, "CORS"),
    ({"admin_token": "short"}, "24 characters"),
    ({"public_base_url": "kiosk:8000"}, "http"),
    ({"env": "production", "host": "0.0.0.0", "public_base_url": "http://127.0.0.1:8000"}, "PUBLIC_BASE_URL"),
    ({"job_runner": "threads"}, "job_runner"),
])
def test_insecure_or_wrong_settings_are_refused_at_start(tmp_path, kw, words):
    with pytest.raises(ValidationError) as e:
        Settings(data_dir=tmp_path, **kw)
    assert words.lower() in str(e.value).lower()


def test_wildcard_cors_is_fine_in_development(tmp_path):
    assert Settings(data_dir=tmp_path, cors_origins=["*"]).cors_origins == ["*"]


def test_blobs_are_written_whole_or_not_at_all(tmp_path, monkeypatch):
    b = BlobStore(tmp_path)
    b.put("motions/a.npz", b"old")
    real = os.replace

    def crash(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", crash)
    with pytest.raises(OSError):
        b.put("motions/a.npz", b"new" * 1000)
    with pytest.raises(OSError):
        with b.atomic_dir("versions/v1") as d:
            (d / "graph.json").write_text("{}")
    monkeypatch.setattr(os, "replace", real)
    assert b.get("motions/a.npz") == b"old"
    assert not b.exists("versions/v1")
    assert sorted(p.name for p in (tmp_path / "motions").iterdir()) == ["a.npz"]  # no temp file left
    assert [p.name for p in (tmp_path / "versions").iterdir()] == []


def test_atomic_dir_replaces_a_folder_and_fails_cleanly(tmp_path):
    b = BlobStore(tmp_path)
    with b.atomic_dir("versions/v1") as d:
        (d / "x").write_bytes(b"1")
    with pytest.raises(RuntimeError):
        with b.atomic_dir("versions/v1") as d:
            (d / "x").write_bytes(b"2")
            raise RuntimeError("job crashed")
    assert b.get("versions/v1/x") == b"1"
    with b.atomic_dir("versions/v1") as d:
        (d / "y").write_bytes(b"3")
    assert b.list("versions/v1") == ["versions/v1/y"]


@pytest.mark.parametrize("key", ["../etc/passwd", "/abs", "a//b", "a/./b", "", "a\\b"])
def test_blob_keys_cannot_leave_the_store(tmp_path, key):
    with pytest.raises(ValueError):
        BlobStore(tmp_path).path(key)


def test_content_addressed_put_is_idempotent(tmp_path):
    b = BlobStore(tmp_path)
    k1, k2 = b.put_content(b"abc"), b.put_content(b"abc")
    assert k1 == k2 and k1.endswith("ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad")


def test_migrations_create_exactly_the_models(db_url):
    from alembic.autogenerate import compare_metadata
    from alembic.migration import MigrationContext

    from kinegraph.db.models import Base
    from kinegraph.db.session import make_engine, migrate

    migrate(db_url)
    migrate(db_url)  # idempotent
    eng = make_engine(db_url)
    try:
        with eng.connect() as c:
            diff = compare_metadata(MigrationContext.configure(c), Base.metadata)
    finally:
        eng.dispose()
    assert diff == []


def test_frame_ranges_and_chunk_joins_never_change_their_inputs():
    import numpy as np

    from factories import chunk_bytes, swing
    from kinegraph.motion.io.chunk_format import join_chunks, parse_chunk
    from kinegraph.services.store import frame_arrays

    m = swing(40, cloud=True)
    before = {k: getattr(m, k).copy() for k in ("joints", "points", "point_offsets", "colors")}
    out = frame_arrays(m, 10, 20)
    for a in out.values():
        a[...] = 0
    chunks = [parse_chunk(chunk_bytes(m, a, b), 20, 100, 10_000) for a, b in ((0, 20), (20, 40))]
    saved = [c.point_offsets.copy() for c in chunks]
    joined = join_chunks(chunks)
    joined["points"][...] = 0
    for k, v in before.items():
        np.testing.assert_array_equal(getattr(m, k), v)
    for c, s in zip(chunks, saved):
        np.testing.assert_array_equal(c.point_offsets, s)


def test_cors_allows_only_the_configured_origins(tmp_path):
    from fastapi.testclient import TestClient

    from factories import make_settings
    from kinegraph.app import create_app

    app = create_app(make_settings(tmp_path, cors_origins=["http://editor.test"]), runner="inline")
    with TestClient(app) as c:
        pre = {"Access-Control-Request-Method": "POST", "Access-Control-Request-Headers": "authorization"}
        ok = c.options("/api/v1/motions", headers={"Origin": "http://editor.test", **pre})
        assert ok.headers.get("access-control-allow-origin") == "http://editor.test"
        bad = c.options("/api/v1/motions", headers={"Origin": "http://evil.test", **pre})
        assert "access-control-allow-origin" not in bad.headers


def test_leftovers_of_killed_writers_are_swept_only_when_old(tmp_path):
    import time

    from factories import make_settings
    from kinegraph.db.models import GraphVersion
    from kinegraph.db.session import make_engine, make_session_factory, migrate
    from kinegraph.services.store import sweep_orphan_versions

    b = BlobStore(tmp_path / "blobs")
    old_tmp = b.path("versions/.tmp-abc")
    old_tmp.mkdir(parents=True)
    young_tmp = b.path("versions/.tmp-young")
    young_tmp.mkdir()
    for name in ("orphan", "kept", "fresh"):
        b.put(f"versions/{name}/graph.json", b"{}")
    past = time.time() - 7200
    for p in (old_tmp, b.path("versions/orphan"), b.path("versions/kept")):
        os.utime(p, (past, past))
    assert b.sweep_temp(["versions"]) == 1 and not old_tmp.exists() and young_tmp.exists()
    url = make_settings(tmp_path).database_url
    migrate(url)
    factory = make_session_factory(make_engine(url))
    with factory() as db:
        from kinegraph.db.models import Animation

        db.add(Animation(id="a" * 32, name="a", motion_ids=[]))
        db.add(GraphVersion(id="kept", animation_id="a" * 32, number=1, kind="build", blob_prefix="versions/kept"))
        db.commit()
        assert sweep_orphan_versions(db, b) == 1
    assert not b.exists("versions/orphan") and b.exists("versions/kept/graph.json") and b.exists("versions/fresh/graph.json")


def test_settings_errors_name_the_problem_but_never_echo_the_admin_token(tmp_path):
    from kinegraph.settings import SettingsError, load_settings

    secret = "never-print-this-token-0123456789"
    with pytest.raises(SettingsError) as e:
        load_settings(data_dir=tmp_path, admin_token=secret, env="production", cors_origins=["*"])
    assert "CORS" in str(e.value) and secret not in str(e.value)
    with pytest.raises(SettingsError) as e:
        load_settings(data_dir=tmp_path, admin_token="short-secret", port=0)
    assert "port" in str(e.value) and "short-secret" not in str(e.value)
