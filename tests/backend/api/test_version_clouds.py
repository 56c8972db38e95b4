"""A stored version carries its clouds: an edited version of a graph whose motions were resampled
(captured at 60 fps, the graph at 30) keeps the deformed clouds of its unchanged splices, deforms the
changed ones and keeps the repair figures (issue 11: the edit job re-attached captured clouds only
where nothing was resampled, so such a version lost every cloud). Its cloud figures are those of
the same edit made in memory on the built graph."""

from __future__ import annotations

import numpy as np

from factories import auth, swing, upload_motion


def _at_60_fps(m):
    return m.replace(fps=60.0, timestamps_us=np.round(np.arange(m.n_frames) * 1e6 / 60.0).astype(np.int64))


def _build_resampled(client, name):
    """Two 60 fps takes with clouds built into an animation at 30 fps: (the takes, the animation, its graph.json)."""
    takes = [_at_60_fps(swing(300, period=80.0, seed=i, cloud=True, name=f"take {i}")) for i in range(2)]
    ids = [upload_motion(client, m, f"t{i}.npz")["id"] for i, m in enumerate(takes)]
    anim = client.post("/api/v1/animations", json={"name": name, "motion_ids": ids, "preset": "default"}, headers=auth()).json()
    job = client.post(f"/api/v1/animations/{anim['id']}/build", headers=auth()).json()
    assert client.get(f"/api/v1/jobs/{job['id']}", headers=auth()).json()["status"] == "succeeded"
    return takes, anim, client.get(f"/api/v1/animations/{anim['id']}/graph", headers=auth()).json()


def _move_loop_start(client, anim, m1):
    """The edit job moving motion m1's loop start 2 frames later: (the new loop, the edited graph.json)."""
    assert m1["loop"] is not None
    new_loop = {"start": m1["loop"]["start"] + 2, "end": m1["loop"]["end"]}
    r = client.post(f"/api/v1/animations/{anim['id']}/edits", json={"loops": {m1["id"]: new_loop}}, headers=auth())
    assert r.status_code == 202, r.text
    assert client.get(f"/api/v1/jobs/{r.json()['id']}", headers=auth()).json()["status"] == "succeeded"
    edited = client.get(f"/api/v1/animations/{anim['id']}/graph", headers=auth()).json()
    assert edited["motions"][0]["loop"]["start"] == new_loop["start"]
    return new_loop, edited


def test_an_edited_version_of_resampled_motions_keeps_its_clouds(sqlite_client):
    client = sqlite_client
    takes, anim, built = _build_resampled(client, "resampled")
    assert built["fps"] == 30 and [m["frames"] for m in built["motions"]] == [150, 150]  # resampled
    n_splices = len(built["splices"]["items"])
    assert built["clouds"]["splices"] == list(range(n_splices)) and n_splices > 0
    m1 = built["motions"][0]
    new_loop, edited = _move_loop_start(client, anim, m1)
    # every splice still has its deformed clouds (the changed one deformed anew), the repair figures stay
    assert "clouds" in edited, "the edited version lost its clouds"
    assert edited["clouds"]["splices"] == list(range(len(edited["splices"]["items"])))
    assert edited["clouds"]["repair"] == built["clouds"]["repair"]
    assert edited["quality"]["clouds"]["shape_gap_after"]["count"] == len(edited["splices"]["items"])
    # the cloud figures are those of the same edit made in memory on the built graph, whose motions
    # keep their clouds and repair report (the fit of shown frames changes with the shown frames:
    # moving the loop start shows two frames fewer)
    from kinegraph.motion.edits import apply_edits
    from kinegraph.motion.params import preset
    from kinegraph.motion.pipeline import build_graph

    expected = apply_edits(build_graph(takes, preset("default")), loops={m1["id"]: new_loop}).to_json()
    assert [m["range"] for m in edited["motions"]] == [m["range"] for m in expected["motions"]]
    assert edited["quality"]["clouds"] == expected["quality"]["clouds"]
    assert edited["quality"]["clouds"]["fit_shown_after"]["frames"] == sum(hi - lo + 1 for lo, hi in
                                                                           (m["range"] for m in edited["motions"]))


def test_a_version_stored_in_the_earlier_layout_still_serves_and_edits(sqlite_client):
    """A version written before one arrays file (graph.json at the top, result/ with splices.npz,
    skeletons.npz and spliced_clouds.npz) is served, mapped and edited after the upgrade; the edit
    keeps every splice's clouds, the captured clouds matched frame by frame as the build resampled."""
    import shutil

    from old_layout import save_old_version

    from kinegraph.db.models import Animation, GraphVersion
    from kinegraph.motion.result import GraphResult

    client = sqlite_client
    _, anim, built = _build_resampled(client, "old")
    blobs = client.app.state.blobs
    with client.app.state.session_factory() as s:
        prefix = s.get(GraphVersion, s.get(Animation, anim["id"]).current_version_id).blob_prefix
    folder = blobs.path(prefix)
    result = GraphResult.load(folder / "result")
    shutil.rmtree(folder / "result")
    save_old_version(result, folder)  # the folder as the server wrote it then
    assert {p.name for p in (folder / "result").iterdir()} == {"graph.json", "splices.npz", "skeletons.npz", "spliced_clouds.npz"}

    served = client.get(f"/api/v1/animations/{anim['id']}/graph", headers=auth()).json()
    assert {k: v for k, v in served.items() if k not in ("splices", "clouds")} == {k: v for k, v in built.items() if k not in ("splices", "clouds")}
    assert served["splices"]["items"] == built["splices"]["items"] and served["clouds"]["repair"] == built["clouds"]["repair"]
    r = client.get(f"/api/v1/animations/{anim['id']}/distance", params={"a": "m1", "b": "m2", "size": 20}, headers=auth())
    assert r.status_code == 200, r.text
    assert r.json()["frames_a"] == 150 and r.json()["min"] is not None

    _, edited = _move_loop_start(client, anim, built["motions"][0])
    assert edited["clouds"]["splices"] == list(range(len(edited["splices"]["items"])))
    assert edited["quality"]["clouds"]["shape_gap_after"]["count"] == len(edited["splices"]["items"])
    # the earlier layout kept only the repair summary, no per-frame figures: the edit cannot carry them
    assert edited["clouds"]["repair"] is None
