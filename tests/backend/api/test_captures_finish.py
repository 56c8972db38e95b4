"""Finishing a capture: streamed joining (same motion as before), the 202 job path, retries, memory."""

from __future__ import annotations

import io
import tracemalloc
from datetime import timedelta

import numpy as np
import pytest
from fastapi.testclient import TestClient

from factories import auth, chunk_bytes, Deferred, make_settings, open_capture, refused, sha, swing
from kinegraph.services.capture_assembly import ChunkRef


@pytest.fixture
def deferred(tmp_path, db_url):
    """(client, runner, app) where every capture finishes in a job the test runs."""
    from kinegraph.app import create_app

    settings = make_settings(tmp_path, db_url, capture_finish_inline_bytes=0)
    app = create_app(settings, runner="inline")
    app.state.test_settings = settings
    with TestClient(app) as c:
        runner = Deferred()
        app.state.runner = runner
        yield c, runner, app


def _upload(client, m, step: int = 25, name: str = "arm raise") -> tuple[str, int]:
    cap = open_capture(client, name=name, fps=30)
    bounds = [(a, min(a + step, m.n_frames)) for a in range(0, m.n_frames, step)]
    for seq, (a, b) in enumerate(bounds):
        data = chunk_bytes(m, a, b)
        r = client.put(f"/api/v1/captures/{cap['id']}/chunks/{seq}", content=data,
                       headers={**auth(), "X-Chunk-SHA256": sha(data)})
        assert r.status_code == 201, r.text
    return cap["id"], len(bounds) - 1


def _stored(app, motion_id: str):
    from kinegraph.db.models import MotionRow
    from kinegraph.services.store import load_motion

    with app.state.session_factory() as s:
        row = s.get(MotionRow, motion_id)
        return row, load_motion(app.state.blobs, row)


def _ctx(app):
    """A job context of a fresh worker (its own worker name) on the app's database and blobs."""
    from kinegraph.jobs.context import JobContext

    return JobContext(app.state.test_settings, app.state.session_factory, app.state.blobs)


def test_small_capture_finishes_in_the_request_with_the_file_save_npz_writes(client):
    from kinegraph.services.store import motion_digest
    from kinegraph.motion.io import save_npz

    m = swing(130, cloud=True, seed=4)
    cid, last = _upload(client, m)
    r = client.post(f"/api/v1/captures/{cid}/finish", json={"last_seq": last}, headers=auth())
    assert r.status_code == 200 and r.json()["status"] == "finished"
    mid = r.json()["motion_id"]
    app = client.app
    row, got = _stored(app, mid)
    want = m.replace(name="arm raise", sensor="kinect_v1", source=f"capture:{cid}", meta={"capture_id": cid})
    assert row.sha256 == motion_digest(want) == motion_digest(got)
    assert (row.frames, row.points, row.valid_frames) == (130, int(m.point_offsets[-1]), int(m.valid.sum()))
    buf = io.BytesIO()
    save_npz(want, buf)
    with np.load(io.BytesIO(app.state.blobs.get(row.blob_key))) as a, np.load(io.BytesIO(buf.getvalue())) as b:
        assert sorted(a.files) == sorted(b.files)
        for k in b.files:
            assert a[k].dtype == b[k].dtype and np.array_equal(a[k], b[k]), k
    assert row.size_bytes == len(app.state.blobs.get(row.blob_key))


def test_skeleton_only_capture_has_no_cloud(client):
    m = swing(60, seed=1)
    cid, last = _upload(client, m, step=20)
    mid = client.post(f"/api/v1/captures/{cid}/finish", json={"last_seq": last}, headers=auth()).json()["motion_id"]
    row, got = _stored(client.app, mid)
    assert got.points is None and got.colors is None and row.points == 0
    np.testing.assert_array_equal(got.joints, m.joints)


def test_large_capture_finishes_in_a_job_and_the_client_polls_until_finished(deferred):
    from kinegraph.db.models import Job, MotionRow
    from kinegraph.jobs.functions import run_job
    from sqlalchemy import func, select

    client, runner, app = deferred
    m = swing(100, cloud=True, seed=2)
    cid, last = _upload(client, m)
    r = client.post(f"/api/v1/captures/{cid}/finish", json={"last_seq": last}, headers=auth())
    assert r.status_code == 202, r.text
    job_id = r.json()["job_id"]
    assert r.json()["status"] == "finishing" and runner.submitted == [job_id]
    st = client.get(f"/api/v1/captures/{cid}", headers=auth()).json()
    assert st["status"] == "finishing" and st["job_id"] == job_id and st["motion_id"] is None
    again = client.post(f"/api/v1/captures/{cid}/finish", json={"last_seq": last}, headers=auth())
    assert again.status_code == 202 and again.json()["job_id"] == job_id and runner.submitted == [job_id]
    data = chunk_bytes(m, 0, 5)
    late = client.put(f"/api/v1/captures/{cid}/chunks/{last + 1}", content=data,
                      headers={**auth(), "X-Chunk-SHA256": sha(data)})
    refused(late, 409, "finishing", "open a new capture")
    assert run_job(_ctx(app),
                   job_id) == "succeeded"
    st = client.get(f"/api/v1/captures/{cid}", headers=auth()).json()
    assert st["status"] == "finished" and st["motion_id"]
    fin = client.post(f"/api/v1/captures/{cid}/finish", json={"last_seq": last}, headers=auth())
    assert fin.status_code == 200 and fin.json() == {"motion_id": st["motion_id"], "status": "finished"}
    job = client.get(f"/api/v1/jobs/{job_id}", headers=auth()).json()
    assert job["status"] == "succeeded" and job["fraction"] == 1.0 and job["kind"] == "finish_capture"
    _row, got = _stored(app, st["motion_id"])
    np.testing.assert_array_equal(got.points, m.points)
    np.testing.assert_array_equal(got.colors, m.colors)
    np.testing.assert_array_equal(got.point_offsets, m.point_offsets)
    with app.state.session_factory() as s:
        assert s.scalar(select(func.count()).select_from(MotionRow)) == 1
        assert s.get(Job, job_id).attempts == 1


def test_a_job_killed_while_joining_or_before_committing_is_retried_into_one_motion(deferred, monkeypatch):
    from kinegraph.db.models import Job, MotionRow, utcnow
    from kinegraph.jobs import finish_capture as fc
    from kinegraph.jobs.functions import run_job
    from kinegraph.jobs.rows import recover_stale
    from sqlalchemy import func, select, update

    client, _runner, app = deferred
    m = swing(75, cloud=True, seed=5)
    cid, last = _upload(client, m)
    job_id = client.post(f"/api/v1/captures/{cid}/finish", json={"last_seq": last}, headers=auth()).json()["job_id"]

    class Killed(BaseException):
        """Stands for the worker process dying (nothing after it runs)."""

    settings = app.state.test_settings

    def lapse():  # the dead worker's lease lapses and the runner queues the job again
        with app.state.session_factory() as s:
            s.execute(update(Job).where(Job.id == job_id).values(lease_until=utcnow() - timedelta(seconds=1)))
            s.commit()
        assert recover_stale(app.state.session_factory, settings.job_max_attempts) == [job_id]

    real_assemble, real_row = fc.assemble_motion, fc.motion_row

    def dies_at_chunk_2(*a, progress, **kw):
        def p(done, total):
            progress(done, total)
            if done == 2:
                raise Killed()
        return real_assemble(*a, progress=p, **kw)

    monkeypatch.setattr(fc, "assemble_motion", dies_at_chunk_2)
    with pytest.raises(Killed):  # first attempt dies while joining
        run_job(_ctx(app), job_id)
    assert app.state.blobs.list("motions") == [] and not list(app.state.blobs.path("motions").glob(".tmp-*"))
    assert client.get(f"/api/v1/captures/{cid}", headers=auth()).json()["status"] == "finishing"
    lapse()
    monkeypatch.setattr(fc, "assemble_motion", real_assemble)
    monkeypatch.setattr(fc, "motion_row", lambda *a: (_ for _ in ()).throw(Killed()))
    with pytest.raises(Killed):  # second attempt dies after writing the blob, before committing
        run_job(_ctx(app), job_id)
    assert len(app.state.blobs.list("motions")) == 1
    assert client.get(f"/api/v1/captures/{cid}", headers=auth()).json()["motion_id"] is None
    lapse()
    monkeypatch.setattr(fc, "motion_row", real_row)
    assert run_job(_ctx(app), job_id) == "succeeded"
    st = client.get(f"/api/v1/captures/{cid}", headers=auth()).json()
    with app.state.session_factory() as s:
        assert s.scalar(select(func.count()).select_from(MotionRow)) == 1
        assert s.get(Job, job_id).attempts == 3
    assert app.state.blobs.list("motions") == [f"motions/{st['motion_id']}.npz"]
    _row, got = _stored(app, st["motion_id"])
    np.testing.assert_array_equal(got.joints, m.joints)


def test_a_cancelled_finish_job_reopens_the_capture_and_stores_nothing(deferred):
    from kinegraph.jobs.functions import run_job

    client, _runner, app = deferred
    cid, last = _upload(client, swing(100, cloud=True, seed=6))
    job_id = client.post(f"/api/v1/captures/{cid}/finish", json={"last_seq": last}, headers=auth()).json()["job_id"]
    client.post(f"/api/v1/jobs/{job_id}/cancel", headers=auth())
    ctx = _ctx(app)
    assert run_job(ctx, job_id) == "skipped"  # cancelled while queued: never runs
    st = client.get(f"/api/v1/captures/{cid}", headers=auth()).json()
    assert st["status"] == "open" and "cancelled" in st["error"] and st["motion_id"] is None
    assert app.state.blobs.list("motions") == []
    assert not list(app.state.blobs.path("motions").glob(".tmp-*"))
    # finishing again after the cancel starts a new job
    r = client.post(f"/api/v1/captures/{cid}/finish", json={"last_seq": last}, headers=auth())
    assert r.status_code == 202 and r.json()["job_id"] != job_id
    assert run_job(ctx, r.json()["job_id"]) == "succeeded"
    assert client.get(f"/api/v1/captures/{cid}", headers=auth()).json()["status"] == "finished"


def test_bad_chunks_fail_the_job_and_reopen_the_capture_with_the_reason(deferred):
    from kinegraph.jobs.functions import run_job

    client, _runner, app = deferred
    m = swing(60, seed=7)
    cap = open_capture(client, name="bad", fps=30)
    for seq, (a, b) in enumerate([(30, 60), (0, 30)]):  # time runs backwards across the chunks
        data = chunk_bytes(m, a, b)
        client.put(f"/api/v1/captures/{cap['id']}/chunks/{seq}", content=data,
                   headers={**auth(), "X-Chunk-SHA256": sha(data)})
    job_id = client.post(f"/api/v1/captures/{cap['id']}/finish", json={"last_seq": 1}, headers=auth()).json()["job_id"]
    ctx = _ctx(app)
    assert run_job(ctx, job_id) == "failed"
    st = client.get(f"/api/v1/captures/{cap['id']}", headers=auth()).json()
    assert st["status"] == "open" and "decrease" in st["error"] and st["motion_id"] is None
    assert client.get(f"/api/v1/jobs/{job_id}", headers=auth()).json()["status"] == "failed"
    assert app.state.blobs.list("motions") == []


def _chunks(blobs, n: int, frames: int = 30, per_frame: int = 4000, seed: int = 0):
    rng = np.random.default_rng(seed)
    refs, size = [], 0
    for seq in range(n):
        pts = rng.normal(0, 1, (frames * per_frame, 3)).astype(np.float32)
        buf = io.BytesIO()
        np.savez(buf, timestamps_us=np.arange(seq * frames, (seq + 1) * frames, dtype=np.int64) * 33_333,
                 joints=rng.normal(0, 1, (frames, 20, 3)).astype(np.float32),
                 joint_conf=np.full((frames, 20), 2, np.uint8), points=pts,
                 point_offsets=np.arange(frames + 1, dtype=np.int64) * per_frame,
                 colors=rng.integers(0, 256, pts.shape).astype(np.uint8))
        data = buf.getvalue()
        size = max(size, len(data))
        refs.append(ChunkRef(seq, blobs.put(f"captures/x{n}/{seq:07d}.npz", data), frames, frames * per_frame))
    return refs, size


def _peak(blobs, refs, key: str) -> int:
    from kinegraph.services.capture_assembly import CaptureHeader, assemble_motion
    from kinegraph.motion.joints import KINECT_V1

    header = CaptureHeader(name="long", fps=30.0, joint_set="kinect_v1", joint_names=KINECT_V1.names)
    tracemalloc.start()
    try:
        done = assemble_motion(blobs, refs, header, key, max_frames=3600, max_points=2_000_000)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert done.points == sum(r.points for r in refs)
    return peak


def test_joining_holds_one_chunk_at_a_time_not_the_whole_cloud(tmp_path):
    """Peak Python/numpy allocation while joining does not grow with the number of chunks."""
    from kinegraph.motion.io.chunk_format import join_chunks, parse_chunk
    from kinegraph.blobs import BlobStore
    from kinegraph.motion.io import load_npz

    blobs = BlobStore(tmp_path / "blobs")
    short, size = _chunks(blobs, 8)
    long, _ = _chunks(blobs, 32, seed=1)
    p_short, p_long = _peak(blobs, short, "motions/short.npz"), _peak(blobs, long, "motions/long.npz")
    cloud_long = sum(r.points for r in long) * 15  # bytes of points + colors of the long take
    assert p_long < p_short + size, (p_short, p_long, size)  # 4x the chunks, not 4x the memory
    assert p_long < cloud_long / 5, (p_long, cloud_long)
    # the same arrays as joining everything in memory
    joined = join_chunks([parse_chunk(blobs.get(r.blob_key), 20, 3600, 2_000_000) for r in long])
    got = load_npz(blobs.path("motions/long.npz"))
    for k in ("timestamps_us", "joints", "joint_conf", "valid", "points", "point_offsets", "colors"):
        np.testing.assert_array_equal(getattr(got, k), joined[k])


def test_finish_does_not_change_the_stored_chunks(tmp_path, db_url):
    """With ``keep_capture_chunks`` the chunk files outlive finishing, byte for byte (without it they
    are removed: test_capture_chunk_cleanup.py)."""
    from kinegraph.app import create_app

    with TestClient(create_app(make_settings(tmp_path, db_url, keep_capture_chunks=True), runner="inline")) as client:
        m = swing(50, cloud=True, seed=8)
        cid, last = _upload(client, m)
        app = client.app
        before = {k: app.state.blobs.get(k) for k in app.state.blobs.list(f"captures/{cid}")}
        assert len(before) == last + 1
        r = client.post(f"/api/v1/captures/{cid}/finish", json={"last_seq": last}, headers=auth())
        assert r.status_code == 200, r.text
        assert {k: app.state.blobs.get(k) for k in app.state.blobs.list(f"captures/{cid}")} == before
