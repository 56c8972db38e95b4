"""Motions: upload in the formats the core reads, list, rename, delete, frames by range."""

from __future__ import annotations

import io

import numpy as np

from factories import auth, motion_npz, refused, swing, upload_motion
from tests_data import msrc12_text


def test_upload_npz_round_trips_and_lists(client):
    m = swing(90, cloud=True)
    row = upload_motion(client, m, "take.npz")
    assert (row["frames"], row["joints"], row["joint_set"]) == (90, 20, "kinect_v1")
    assert row["points"] == int(m.point_offsets[-1]) and row["valid_frames"] == 90
    listed = client.get("/api/v1/motions", headers=auth()).json()
    assert listed["total"] == 1 and listed["items"][0]["id"] == row["id"]
    r = client.get(f"/api/v1/motions/{row['id']}/frames?start=10&stop=20", headers=auth())
    with np.load(io.BytesIO(r.content)) as z:
        np.testing.assert_array_equal(z["joints"], m.joints[10:20])
        a, b = m.point_offsets[10], m.point_offsets[20]
        np.testing.assert_array_equal(z["points"], m.points[a:b])
        assert z["point_offsets"][0] == 0 and z["point_offsets"][-1] == b - a


def test_frames_as_json(client):
    m = swing(30)
    mid = upload_motion(client, m)["id"]
    j = client.get(f"/api/v1/motions/{mid}/frames?start=5&stop=8&format=json", headers=auth()).json()
    assert (j["start"], j["stop"]) == (5, 8) and "points" not in j
    np.testing.assert_allclose(np.array(j["joints"]), m.joints[5:8], atol=1e-7)
    assert j["timestamps_us"] == m.timestamps_us[5:8].tolist()


def test_upload_a_text_format_autodetected(client):
    r = client.post("/api/v1/motions", files={"file": ("P1_1_1_p06.csv", msrc12_text(60), "text/csv")},
                    headers=auth())
    assert r.status_code == 201, r.text
    (row,) = r.json()
    assert row["frames"] == 60 and row["joints"] == 20


def test_rename_and_delete(client, settings):
    mid = upload_motion(client, swing(20))["id"]
    r = client.patch(f"/api/v1/motions/{mid}", json={"name": "arm circles"}, headers=auth())
    assert r.status_code == 200 and r.json()["name"] == "arm circles"
    refused(client.patch(f"/api/v1/motions/{mid}", json={"name": ""}, headers=auth()), 422, "name")
    assert client.delete(f"/api/v1/motions/{mid}", headers=auth()).status_code == 204
    refused(client.get(f"/api/v1/motions/{mid}", headers=auth()), 404, "motion", mid)
    assert not list((settings.blob_dir / "motions").glob("*.npz"))


def test_upload_names_a_single_clip(client):
    r = client.post("/api/v1/motions?name=jumping%20jacks", files={"file": ("x.npz", motion_npz(swing(20)))},
                    headers=auth())
    assert r.json()[0]["name"] == "jumping jacks"


def test_upload_does_not_change_the_stored_motion_later(client):
    m = swing(40)
    before = m.joints.copy()
    mid = upload_motion(client, m)["id"]
    client.patch(f"/api/v1/motions/{mid}", json={"name": "x"}, headers=auth())
    np.testing.assert_array_equal(m.joints, before)


def _dataset(*parts):
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location("root_conftest", Path(__file__).resolve().parents[2] / "conftest.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.dataset_path(*parts)


def test_upload_a_real_msrc12_recording(sqlite_client):
    p = _dataset("kinect_v1", "msrc12", "P1_1_1_p06.csv")
    r = sqlite_client.post("/api/v1/motions", files={"file": (p.name, p.read_bytes(), "text/csv")}, headers=auth())
    assert r.status_code == 201, r.text
    (row,) = r.json()
    assert row["frames"] == 1027 and row["joints"] == 20 and 0 < row["valid_frames"] <= 1027


def test_upload_a_utkinect_take_zipped_with_its_labels_gives_one_motion_per_action(client):
    import zipfile

    src = _dataset("kinect_v1", "utkinect", "joints_s01_e01.txt").parent
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.write(src / "joints_s01_e01.txt", "joints_s01_e01.txt")
        zf.write(src / "actionLabel.txt", "actionLabel.txt")
    r = client.post("/api/v1/motions", files={"file": ("s01_e01.zip", buf.getvalue(), "application/zip")}, headers=auth())
    assert r.status_code == 201, r.text
    assert [m["name"] for m in r.json()][:3] == ["walk", "sitDown", "standUp"] and len(r.json()) == 10


def test_downloaded_frames_upload_again_as_the_same_motion(client):
    m = swing(40, joints=25, joint_set="kinect_v2", cloud=True, name="lean")
    row = upload_motion(client, m)
    client.patch(f"/api/v1/motions/{row['id']}", json={"name": "lean left"}, headers=auth())
    whole = client.get(f"/api/v1/motions/{row['id']}/frames", headers=auth())
    again = client.post("/api/v1/motions", files={"file": ("download.npz", whole.content)}, headers=auth())
    assert again.status_code == 201, again.text  # a script can copy a motion between servers
    (copy,) = again.json()
    assert copy["sha256"] == row["sha256"] and copy["joint_set"] == "kinect_v2" and copy["name"] == "lean left"
    part = client.get(f"/api/v1/motions/{row['id']}/frames?start=10&stop=30&points=false", headers=auth())
    (clip,) = client.post("/api/v1/motions", files={"file": ("clip.npz", part.content)}, headers=auth()).json()
    assert clip["frames"] == 20 and clip["points"] == 0 and clip["fps"] == row["fps"]


def test_list_offset_beyond_the_database_integers_is_422(client):
    """Found by the schema fuzz test: an offset past 2**63 overflowed SQLite (a 500)."""
    ok = client.get("/api/v1/motions?offset=1000000000000", headers=auth())
    assert ok.status_code == 200 and ok.json()["items"] == []
    r = client.get(f"/api/v1/motions?offset={2**63}", headers=auth())
    refused(r, 422, '"query", "offset"', "less than or equal to 1000000000000")
