"""Bad input gets a 4xx answer saying what is wrong, and nothing is stored (DESIGN.md section 7)."""

from __future__ import annotations

import io

import numpy as np
import pytest
from fastapi.testclient import TestClient

from factories import auth, chunk_bytes, make_settings, open_capture, put_chunk, refused, sha, swing

M = swing(40, cloud=True)
GOOD = chunk_bytes(M, 0, 20)


def _npz(**arrays) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def _bad_points():
    p = M.points[: int(M.point_offsets[20])].copy()
    p[3, 1] = np.inf
    return chunk_bytes(M, 0, 20, points=p)


def _nan_joints():
    j = M.joints[:20].copy()
    j[5, 2, 0] = np.nan
    return chunk_bytes(M, 0, 20, joints=j)


CHUNKS = {
    "random bytes": (b"\x00garbage" * 50, None, 400, "not an .npz"),
    "truncated npz": (GOOD[: len(GOOD) // 2], None, 400, "npz"),
    "checksum mismatch": (GOOD, "0" * 64, 400, "checksum"),
    "bad checksum header": (GOOD, "xyz", 400, "64 hex"),
    "no joints": (_npz(timestamps_us=M.timestamps_us[:5], joint_conf=M.joint_conf[:5]), None, 422, "joints"),
    "joints (F, J, 2)": (chunk_bytes(M, 0, 20, joints=M.joints[:20, :, :2]), None, 422, "shape"),
    "NaN joint": (_nan_joints(), None, 422, "NaN"),
    "inf point": (_bad_points(), None, 422, "NaN or infinite"),
    "joint count differs": (chunk_bytes(swing(20, joints=25), 0, 20), None, 422, "25 joints"),
    "conf shape": (chunk_bytes(M, 0, 20, joint_conf=M.joint_conf[:19]), None, 422, "joint_conf"),
    "offsets past points": (chunk_bytes(M, 0, 20, point_offsets=M.point_offsets[:21] + 1), None, 422, "point_offsets"),
    "points without offsets": (chunk_bytes(M, 0, 20, point_offsets=None, colors=None), None, 422, "go together"),
    "timestamps decrease": (chunk_bytes(M, 0, 20, timestamps_us=M.timestamps_us[:20][::-1].copy()), None, 422, "decrease"),
    "object array": (_npz(timestamps_us=np.array([1, "a"], dtype=object)), None, 422, "objects"),
    "string joints": (chunk_bytes(M, 0, 20, joints=np.full((20, 20, 3), "a")), None, 422, "float32"),
    "too many frames": (chunk_bytes(swing(60), 0, 60), None, 413, "frames"),
    "too many points": (chunk_bytes(swing(20, cloud=True), 0, 20,
                                    points=np.zeros((5000, 3), np.float32),
                                    point_offsets=np.linspace(0, 5000, 21).astype(np.int64), colors=None), None, 413, "points"),
    "absurd coordinates": (chunk_bytes(M, 0, 20, joints=M.joints[:20] * 1e6), None, 422, "1000 m"),
}


@pytest.fixture(scope="module")
def small_client(tmp_path_factory):
    from kinegraph.app import create_app

    s = make_settings(tmp_path_factory.mktemp("bad"), max_chunk_frames=50, max_chunk_points=4000,
                      max_upload_bytes=2_000_000)
    with TestClient(create_app(s, runner="inline")) as c:
        yield c, s


@pytest.mark.parametrize("case", list(CHUNKS))
def test_bad_chunk_is_refused_and_nothing_is_stored(small_client, case):
    client, settings = small_client
    data, digest, status, words = CHUNKS[case]
    cap = open_capture(client)
    r = put_chunk(client, cap["id"], 0, data, digest=digest)
    assert r.status_code == status, r.text
    assert words.lower() in r.json()["detail"].lower()
    assert client.get(f"/api/v1/captures/{cap['id']}", headers=auth()).json()["received"] == []
    assert not (settings.blob_dir / "captures" / cap["id"]).exists()
    r = put_chunk(client, cap["id"], 0, chunk_bytes(M, 0, 20))  # a good chunk still goes in afterwards
    assert r.status_code == 201


def test_body_over_the_upload_limit_is_413(small_client):
    client, _ = small_client
    cap = open_capture(client)
    big = b"x" * 2_100_000
    r = put_chunk(client, cap["id"], 0, big, digest=sha(big))
    assert r.status_code == 413 and "limit" in r.json()["detail"]


def test_missing_checksum_header_is_422(small_client):
    client, _ = small_client
    cap = open_capture(client)
    r = client.put(f"/api/v1/captures/{cap['id']}/chunks/0", content=GOOD, headers=auth())
    refused(r, 422, "x-chunk-sha256")


@pytest.mark.parametrize("body, named", [
    ({"name": "", "fps": 30}, "name"), ({"name": "x", "fps": 0}, "fps"), ({"name": "x", "fps": 1e9}, "fps"),
    ({"name": "x", "fps": 30, "joint_set": "smpl"}, "smpl"),
    ({"name": "x", "fps": 30, "joint_set": "bvh", "joint_names": []}, "joint names"),
    ({"name": "x", "fps": 30, "intrinsics": {"fx": -1, "fy": 1, "cx": 0, "cy": 0, "width": 1, "height": 1}}, "fx"),
])
def test_bad_capture_open_is_422(small_client, body, named):
    client, _ = small_client
    refused(client.post("/api/v1/captures", json=body, headers=auth()), 422, named)


#: case -> (file name, bytes, what the refusal must name)
FILES = {
    "unknown format": ("notes.txt", b"hello, this is not a motion\n" * 20, "notes.txt"),
    "a PNG image": ("picture.png", b"\x89PNG\r\n\x1a\n" + b"\x00" * 200, "picture.png"),
    "empty": ("empty.csv", b"", "empty"),
    "truncated npz": ("take.npz", GOOD[:300], "take.npz"),
    "npz of another kind": ("weights.npz", _npz(w=np.zeros((3, 3))), "weights.npz"),
    "csv with NaN": ("P1_1_1_p06.csv", ("0 " + " ".join(["nan"] * 80) + "\n").encode() * 5, "P1_1_1_p06.csv"),
}


@pytest.mark.parametrize("case", list(FILES))
def test_bad_motion_file_is_refused_and_nothing_is_stored(small_client, case):
    client, settings = small_client
    name, data, named = FILES[case]
    before = client.get("/api/v1/motions", headers=auth()).json()["total"]
    r = client.post("/api/v1/motions", files={"file": (name, data, "application/octet-stream")}, headers=auth())
    assert 400 <= r.status_code < 500, r.text
    refused(r, r.status_code, named)
    assert client.get("/api/v1/motions", headers=auth()).json()["total"] == before


def test_bad_frame_range_is_422(small_client):
    from factories import upload_motion

    client, _ = small_client
    mid = upload_motion(client, swing(30))["id"]
    for q, named in (("start=30", "30..30 is outside 0..30"), ("start=5&stop=5", "5..5"), ("start=0&stop=31", "0..31"), ("start=-1", "start")):
        refused(client.get(f"/api/v1/motions/{mid}/frames?{q}", headers=auth()), 422, named)


def test_streamed_body_without_length_is_cut_off_at_the_limit(small_client):
    client, settings = small_client
    cap = open_capture(client)

    def stream():
        for _ in range(30):
            yield b"y" * 100_000

    r = client.put(f"/api/v1/captures/{cap['id']}/chunks/0", content=stream(),
                   headers={**auth(), "X-Chunk-SHA256": "0" * 64})
    assert r.status_code == 413 and "limit" in r.json()["detail"]
    assert client.get(f"/api/v1/captures/{cap['id']}", headers=auth()).json()["received"] == []


def test_oversized_motion_file_is_413(small_client):
    client, _ = small_client
    r = client.post("/api/v1/motions", files={"file": ("big.npz", b"z" * 2_100_000)}, headers=auth())
    refused(r, 413, "limit")
