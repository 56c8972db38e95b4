"""The capture upload protocol of backend/docs/wire-format.md."""

from __future__ import annotations

import io

import numpy as np

from factories import auth, chunk_bytes, open_capture, put_chunk, sha, swing
from kinegraph.services.store import motion_digest


def test_upload_in_any_order_then_finish_gives_the_same_motion(client):
    m = swing(100, cloud=True)
    cap = open_capture(client, client_capture_id="take-1")
    assert cap["status"] == "open" and cap["received"] == [] and cap["motion_id"] is None
    bounds = [(0, 30), (30, 60), (60, 90), (90, 100)]
    for seq in (3, 0, 2):
        a, b = bounds[seq]
        assert put_chunk(client, cap["id"], seq, chunk_bytes(m, a, b)).status_code == 201
    st = client.get(f"/api/v1/captures/{cap['id']}", headers=auth()).json()
    assert st["received"] == [0, 2, 3] and st["missing"] == [[1, 1]] and st["frames"] == 70
    r = client.post(f"/api/v1/captures/{cap['id']}/finish", json={"last_seq": 3}, headers=auth())
    assert r.status_code == 409 and r.json()["missing"] == [[1, 1]]
    assert put_chunk(client, cap["id"], 1, chunk_bytes(m, 30, 60)).status_code == 201
    r = client.post(f"/api/v1/captures/{cap['id']}/finish", json={"last_seq": 3}, headers=auth())
    assert r.status_code == 200, r.text
    mid = r.json()["motion_id"]
    again = client.post(f"/api/v1/captures/{cap['id']}/finish", json={"last_seq": 3}, headers=auth())
    assert again.json()["motion_id"] == mid
    row = client.get(f"/api/v1/motions/{mid}", headers=auth()).json()
    assert row["frames"] == 100 and row["points"] == int(m.point_offsets[-1]) and row["name"] == "arm raise"
    frames = client.get(f"/api/v1/motions/{mid}/frames", headers=auth())
    with np.load(io.BytesIO(frames.content)) as z:
        np.testing.assert_array_equal(z["joints"], m.joints)
        np.testing.assert_array_equal(z["points"], m.points)
        np.testing.assert_array_equal(z["point_offsets"], m.point_offsets)
        np.testing.assert_array_equal(z["colors"], m.colors)
    assert row["sha256"] == motion_digest(m.replace(name="arm raise", sensor="kinect_v1"))


def test_chunk_put_is_idempotent_and_conflicts_are_refused(client):
    m = swing(40)
    cap = open_capture(client)
    data = chunk_bytes(m, 0, 20)
    assert put_chunk(client, cap["id"], 0, data).status_code == 201
    assert put_chunk(client, cap["id"], 0, data).status_code == 200
    other = chunk_bytes(m, 20, 40)
    r = put_chunk(client, cap["id"], 0, other)
    assert r.status_code == 409 and "different chunk" in r.json()["detail"]


def test_open_is_idempotent_by_client_capture_id(client):
    a = client.post("/api/v1/captures", json={"name": "x", "fps": 30, "client_capture_id": "abc"}, headers=auth())
    b = client.post("/api/v1/captures", json={"name": "x", "fps": 30, "client_capture_id": "abc"}, headers=auth())
    assert (a.status_code, b.status_code) == (201, 200) and a.json()["id"] == b.json()["id"]


def test_finish_refuses_decreasing_time_across_chunks_and_stores_nothing(client):
    m = swing(40)
    cap = open_capture(client)
    put_chunk(client, cap["id"], 0, chunk_bytes(m, 20, 40))
    put_chunk(client, cap["id"], 1, chunk_bytes(m, 0, 20))
    r = client.post(f"/api/v1/captures/{cap['id']}/finish", json={"last_seq": 1}, headers=auth())
    assert r.status_code == 422 and "decrease" in r.json()["detail"]
    assert client.get("/api/v1/motions", headers=auth()).json()["total"] == 0


def test_nite_capture_with_its_joint_count(client):
    m = swing(30, joints=15)
    cap = open_capture(client, joint_set="nite")
    assert cap["joints"] == 15
    assert put_chunk(client, cap["id"], 0, chunk_bytes(m, 0, 30)).status_code == 201
    r = put_chunk(client, cap["id"], 1, chunk_bytes(swing(30), 0, 30))
    assert r.status_code == 422 and "15" in r.json()["detail"]


def test_sha_header_is_case_insensitive_hex(client):
    cap = open_capture(client)
    data = chunk_bytes(swing(10), 0, 10)
    assert put_chunk(client, cap["id"], 0, data, digest=sha(data).upper()).status_code == 201
    assert client.get(f"/api/v1/captures/{cap['id']}", headers=auth()).json()["received"] == [0]  # stored under its seq


def test_open_accepts_nulls_for_optional_fields(client):
    r = client.post("/api/v1/captures", json={"name": "x", "fps": 30, "joint_set": "kinect_v1", "joint_names": None,
                                              "sensor": None, "intrinsics": None, "client_capture_id": None},
                    headers=auth())
    assert r.status_code == 201, r.text


def test_list_open_captures_for_the_editor(client):
    a = open_capture(client, name="first")
    b = open_capture(client, name="second")
    put_chunk(client, b["id"], 0, chunk_bytes(swing(10), 0, 10))
    client.post(f"/api/v1/captures/{b['id']}/finish", json={"last_seq": 0}, headers=auth())
    opened = client.get("/api/v1/captures?status=open", headers=auth()).json()
    assert [c["id"] for c in opened] == [a["id"]]
    assert len(client.get("/api/v1/captures", headers=auth()).json()) == 2


def test_concurrent_uploads_of_one_chunk_store_it_once(client):
    from concurrent.futures import ThreadPoolExecutor

    cap = open_capture(client)
    data = chunk_bytes(swing(30, cloud=True), 0, 30)
    with ThreadPoolExecutor(6) as pool:
        codes = sorted(pool.map(lambda _: put_chunk(client, cap["id"], 0, data).status_code, range(6)))
    assert codes.count(201) == 1 and codes.count(200) == 5, codes
    assert client.get(f"/api/v1/captures/{cap['id']}", headers=auth()).json()["received"] == [0]
