"""Issue 13, case 9: a finished capture's chunk files are removed once its motion is committed.

In the request (small captures) and in the ``finish_capture`` job (large ones); kept with
``keep_capture_chunks``; left-overs of a stop between commit and removal go at the next start.
The capture's status (received numbers, frame counts) and the motion stay whole.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from fastapi.testclient import TestClient

from factories import auth, chunk_bytes, make_settings, open_capture, put_chunk, swing


def _files(settings, cid: str) -> list[Path]:
    root = Path(settings.blob_dir) / "captures" / cid
    return sorted(p for p in root.rglob("*") if p.is_file()) if root.exists() else []


def _upload(client, m, step: int = 20) -> tuple[str, list[bytes]]:
    cap = open_capture(client)
    chunks = [chunk_bytes(m, a, min(a + step, m.n_frames)) for a in range(0, m.n_frames, step)]
    for seq, data in enumerate(chunks):
        assert put_chunk(client, cap["id"], seq, data).status_code == 201
    return cap["id"], chunks


def _finish(client, cid: str, last: int) -> str:
    r = client.post(f"/api/v1/captures/{cid}/finish", json={"last_seq": last}, headers=auth())
    assert r.status_code == 200, r.text
    return r.json()["motion_id"]


def _assert_motion_whole(client, mid: str, m) -> None:
    frames = client.get(f"/api/v1/motions/{mid}/frames", headers=auth())
    assert frames.status_code == 200, frames.text
    with np.load(io.BytesIO(frames.content)) as z:
        np.testing.assert_array_equal(z["joints"], m.joints)
        np.testing.assert_array_equal(z["points"], m.points)


def test_finishing_in_the_request_removes_the_chunk_files_and_keeps_the_status(client, settings):
    m = swing(60, cloud=True, seed=3)
    cid, chunks = _upload(client, m)
    assert len(_files(settings, cid)) == 3
    mid = _finish(client, cid, 2)
    assert _files(settings, cid) == [] and not (Path(settings.blob_dir) / "captures" / cid).exists()
    st = client.get(f"/api/v1/captures/{cid}", headers=auth()).json()
    assert st["status"] == "finished" and st["received"] == [0, 1, 2] and st["frames"] == 60 and st["motion_id"] == mid
    _assert_motion_whole(client, mid, m)
    # the same chunk again is still harmless (200, nothing stored); other bytes still 409
    again = put_chunk(client, cid, 1, chunks[1])
    assert again.status_code == 200 and again.json()["stored"] is False
    assert _files(settings, cid) == []
    other = put_chunk(client, cid, 1, chunks[0])
    assert other.status_code == 409 and "different chunk" in other.json()["detail"]
    # finishing again answers the same motion; the live preview answers without a frame
    assert _finish(client, cid, 2) == mid
    p = client.get(f"/api/v1/captures/{cid}/preview", headers=auth())
    assert p.status_code == 200 and p.json()["frame"] is None and p.json()["motion_id"] == mid


def test_finishing_in_a_job_removes_the_chunk_files(tmp_path, db_url):
    from kinegraph.app import create_app

    settings = make_settings(tmp_path, db_url, capture_finish_inline_bytes=0)
    with TestClient(create_app(settings, runner="inline")) as client:
        m = swing(60, cloud=True, seed=4)
        cid, _ = _upload(client, m)
        assert len(_files(settings, cid)) == 3
        r = client.post(f"/api/v1/captures/{cid}/finish", json={"last_seq": 2}, headers=auth())
        assert r.status_code == 200, r.text  # the inline runner ran the job within the request
        jobs = client.get("/api/v1/jobs", headers=auth()).json()
        assert [(j["kind"], j["status"]) for j in jobs] == [("finish_capture", "succeeded")]
        st = client.get(f"/api/v1/captures/{cid}", headers=auth()).json()
        assert st["status"] == "finished" and st["frames"] == 60, st
        assert _files(settings, cid) == []
        _assert_motion_whole(client, st["motion_id"], m)


def test_keep_capture_chunks_keeps_them_and_a_later_start_without_it_removes_them(tmp_path, db_url):
    from kinegraph.app import create_app

    keep = make_settings(tmp_path, db_url, keep_capture_chunks=True)
    with TestClient(create_app(keep, runner="inline")) as client:
        m = swing(40, seed=5)
        cid, _ = _upload(client, m)
        open_id = open_capture(client, client_capture_id="still open")["id"]
        assert put_chunk(client, open_id, 0, chunk_bytes(m, 0, 20)).status_code == 201
        mid = _finish(client, cid, 1)
        assert len(_files(keep, cid)) == 2
    # as a server stopped between the commit and the removal leaves them: swept at the next start
    with TestClient(create_app(make_settings(tmp_path, db_url), runner="inline")) as client:
        assert _files(keep, cid) == []
        assert len(_files(keep, open_id)) == 1  # an open capture's chunks are never touched
        assert client.get(f"/api/v1/motions/{mid}", headers=auth()).status_code == 200
