"""Routes the editor needs: the DistMotion heat map of a motion pair, parameter presets, and the
live preview of a capture being recorded."""

from __future__ import annotations

import json

import numpy as np
import pytest

from factories import auth, chunk_bytes, new_token, open_capture, put_chunk, refused, swing, upload_motion
from kinegraph.motion.graph.align import aligned_dist_motion
from kinegraph.motion.graph.distance import dist_motion
from kinegraph.motion.synth.synthetic import demo_motions

_DEMO = demo_motions()


@pytest.fixture
def built(sqlite_client):
    client = sqlite_client
    ids = [upload_motion(client, m, f"{m.name}.npz")["id"] for m in _DEMO[:2]]
    anim = client.post("/api/v1/animations", json={"name": "demo", "motion_ids": ids}, headers=auth()).json()
    assert client.post(f"/api/v1/animations/{anim['id']}/build", headers=auth()).status_code == 202
    graph = client.get(f"/api/v1/animations/{anim['id']}/graph", headers=auth()).json()
    return client, anim, graph


def _skeletons(client, anim_id):
    """The version's prepared skeletons as the stored result reads back (``GraphResult.load``)."""
    app = client.app
    from kinegraph.db.models import Animation, GraphVersion
    from kinegraph.motion.result import GraphResult

    with app.state.session_factory() as s:
        v = s.get(GraphVersion, s.get(Animation, anim_id).current_version_id)
        r = GraphResult.load(app.state.blobs.path(f"{v.blob_prefix}/result"))
    out = {"joint_masks": r.joint_masks}
    for i, m in enumerate(r.motions):
        out[f"joints_{i}"], out[f"valid_{i}"] = m.joints, m.valid
    return out


def test_heat_map_is_the_core_distmotion_reduced_by_cell_minimum(built):
    client, anim, graph = built
    r = client.get(f"/api/v1/animations/{anim['id']}/distance", params={"a": "m1", "b": "m2", "size": 40}, headers=auth())
    assert r.status_code == 200, r.text
    h = r.json()
    sk = _skeletons(client, anim["id"])
    mask = sk["joint_masks"][0].astype(bool) & sk["joint_masks"][1].astype(bool)
    A, va, B, vb = sk["joints_0"], sk["valid_0"].astype(bool), sk["joints_1"], sk["valid_1"].astype(bool)
    N = graph["params"]["window"]
    assert h["aligned"] == graph["params"]["align"]["enabled"] and h["reduction"] == "min"
    if h["aligned"]:  # each pair after its own floor transform, by the reference kernel
        D, _, _ = aligned_dist_motion(A, va, B, vb, N, mask, np.arange(len(A)), np.arange(len(B)))
    else:
        D = dist_motion(A, va, B, vb, N, mask).astype(np.float64)
    sr, sc = h["step_rows"], h["step_cols"]
    assert h["frames_a"] == D.shape[0] and h["frames_b"] == D.shape[1]
    assert len(h["values"]) <= 40 and len(h["values"][0]) <= 40
    assert h["row_frames"] == list(range(0, D.shape[0], sr)) and h["col_frames"] == list(range(0, D.shape[1], sc))
    for i, r0 in enumerate(h["row_frames"]):
        for j, c0 in enumerate(h["col_frames"]):
            cell = D[r0:r0 + sr, c0:c0 + sc]
            fin = cell[np.isfinite(cell)]
            if fin.size:
                assert h["values"][i][j] == pytest.approx(fin.min(), abs=1e-4)
            else:
                assert h["values"][i][j] is None  # windows leaving the motion are undefined
    # each transition's cost lies in (or above the minimum of) the cell that holds its frame pair
    for t in graph["transitions"]:
        if (t["from"], t["to"]) == ("m1", "m2"):
            p, q = t["from_frame"], t["to_frame"] - 1
            assert h["values"][p // sr][q // sc] <= t["cost"] + 1e-3


def test_heat_map_of_a_motion_with_itself_is_zero_on_the_diagonal(built):
    client, anim, _ = built
    h = client.get(f"/api/v1/animations/{anim['id']}/distance", params={"a": "m1", "b": "m1", "size": 1000},
                   headers=auth()).json()
    assert h["step_rows"] == h["step_cols"] == 1
    diag = [h["values"][i][i] for i in range(h["frames_a"]) if h["values"][i][i] is not None]
    assert diag and max(diag) == pytest.approx(0.0, abs=1e-4)
    assert h["min"] == pytest.approx(0.0, abs=1e-4) and h["max"] > 0.1


def test_heat_map_refusals(built, sqlite_client):
    client, anim, _ = built
    r = client.get(f"/api/v1/animations/{anim['id']}/distance", params={"a": "m1", "b": "m7"}, headers=auth())
    assert r.status_code == 422 and "m7" in r.json()["detail"] and "m1" in r.json()["detail"]
    agent = new_token(client, "agent")
    assert client.get(f"/api/v1/animations/{anim['id']}/distance", params={"a": "m1", "b": "m2"},
                      headers=auth(agent)).status_code == 403
    other = client.post("/api/v1/animations", json={"name": "x", "motion_ids": anim["motion_ids"]}, headers=auth()).json()
    r = client.get(f"/api/v1/animations/{other['id']}/distance", params={"a": "m1", "b": "m2"}, headers=auth())
    assert r.status_code == 404 and "build" in r.json()["detail"]


def test_presets_list_both_with_the_paper_values(sqlite_client):
    r = sqlite_client.get("/api/v1/presets", headers=auth())
    assert r.status_code == 200
    p = r.json()["presets"]
    assert set(p) == {"default", "paper"}
    assert p["paper"]["window"] == p["default"]["window"] == 5
    assert p["paper"]["align"]["enabled"] is False and p["paper"]["splice"]["n"] == 2
    json.dumps(p, allow_nan=False)  # JSON-clean (infinities as "inf")


def test_capture_preview_shows_the_newest_frame_received(sqlite_client):
    client = sqlite_client
    m = swing(60, cloud=True, name="arm raise")
    cap = open_capture(client)
    empty = client.get(f"/api/v1/captures/{cap['id']}/preview", headers=auth()).json()
    assert empty["frame"] is None and empty["capture"]["frames"] == 0
    assert put_chunk(client, cap["id"], 0, chunk_bytes(m, 0, 30)).status_code == 201
    assert put_chunk(client, cap["id"], 1, chunk_bytes(m, 30, 45)).status_code == 201
    r = client.get(f"/api/v1/captures/{cap['id']}/preview", params={"points": 10}, headers=auth())
    assert r.status_code == 200, r.text
    p = r.json()
    assert p["seq"] == 1 and p["frame"] == 44 and p["capture"]["frames"] == 45 and p["valid"] is True
    np.testing.assert_allclose(p["joints"], m.joints[44], atol=1e-4)
    a, b = int(m.point_offsets[44]), int(m.point_offsets[45])
    own = m.points[a:b]
    assert 0 < len(p["points"]) <= 10
    for pt in p["points"]:
        assert np.abs(own - np.array(pt)).max(axis=1).min() < 1e-4  # a point of that frame's cloud
    agent = new_token(client, "agent")
    refused(client.get(f"/api/v1/captures/{cap['id']}/preview", headers=auth(agent)), 403, "agent token", "scope")
    refused(client.get("/api/v1/captures/nope/preview", headers=auth()), 404, "capture", "nope")


def test_a_renamed_motion_shows_its_new_name_after_the_next_edit(built):
    """The editor renames a button by renaming the library motion, then sends an edit job."""
    client, anim, graph = built
    mid = anim["motion_ids"][0]
    assert client.patch(f"/api/v1/motions/{mid}", json={"name": "big arm raise"}, headers=auth()).status_code == 200
    r = client.post(f"/api/v1/animations/{anim['id']}/edits", json={"transitions": graph["transitions"]}, headers=auth())
    assert r.status_code == 202, r.text
    new = client.get(f"/api/v1/animations/{anim['id']}/graph", headers=auth()).json()
    assert [m["name"] for m in new["motions"]] == ["big arm raise", graph["motions"][1]["name"]]
    manifest = client.get(f"/api/v1/animations/{anim['id']}/package/manifest.json", headers=auth()).json()
    assert manifest["motions"][0]["name"] == "big arm raise"
    # and a fresh build uses the library's name as well
    assert client.post(f"/api/v1/animations/{anim['id']}/build", headers=auth()).status_code == 202
    assert client.get(f"/api/v1/animations/{anim['id']}/graph", headers=auth()).json()["motions"][0]["name"] == "big arm raise"
