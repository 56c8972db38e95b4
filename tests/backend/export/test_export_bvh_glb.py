"""BVH and GLB exports of a graph of real takes: the BVH round trip through our own reader, and
Blender (its own BVH and glTF importers, headless) opening both."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

from kinegraph.export import export_result
from kinegraph.export.clip import clip_joints, route_clip
from kinegraph.export.rig import fit_rig, position_error
from kinegraph.motion.io import bvh as bvh_reader
from kinegraph.motion.joints import KINECT_V1_BONES, KINECT_V1_NAMES, NITE
from kinegraph.motion.pipeline import GraphResult

PROBE = Path(__file__).with_name("blender_probe.py")


@pytest.fixture(scope="module")
def result(real_graph_dir):
    return GraphResult.load(real_graph_dir)


def _read_back(path: Path):
    return bvh_reader.read(path.read_bytes(), source=path.name)[0]


@pytest.mark.parametrize("mid", ["m1", "m2"])  # m1: MSRC-12 p06, m2: a Kinder-Gator take
def test_bvh_round_trip_through_our_reader(result, tmp_path, mid):
    out = tmp_path / f"{mid}.bvh"
    rep = export_result(result, "bvh", out, motion=mid)
    back = _read_back(out)
    assert back.meta["unit"] == "m" and back.meta["up_axis"] == "y"  # the reader infers what we wrote
    b1 = back.to_kinect_v1()
    i = result.index(mid)
    m = result.motions[i]
    assert b1.n_frames == m.n_frames == rep["frames"]
    present = result.joint_masks[i]
    d = np.linalg.norm(b1.joints[m.valid][:, present] - m.joints[m.valid][:, present], axis=-1)
    med, p95 = float(np.median(d)), float(np.percentile(d, 95))
    print(f"\n{mid} ({m.name}): BVH round trip median {100 * med:.2f} cm, p95 {100 * p95:.2f} cm over {d.size} positions")
    assert med < 0.02
    # the report says the same figure as measured through the reader
    assert rep["position_error_m"]["median"] == pytest.approx(med, abs=1e-4)
    bones = np.asarray(KINECT_V1_BONES)
    lengths = np.linalg.norm(b1.joints[:, bones[:, 1]] - b1.joints[:, bones[:, 0]], axis=-1)
    assert np.ptp(lengths, axis=0).max() < 1e-4  # every bone keeps one length over the take
    assert lengths.max() > 0.2  # and they are real bones, not a collapsed skeleton


def test_route_bvh_plays_the_players_frames(result, tmp_path):
    clip = route_clip(result, ["m1", "m2"])
    spliced = [fr for fr in clip.frames if fr[2] >= 0]
    assert spliced and {fr[0] for fr in clip.frames} == {0, 1}
    rep = export_result(result, "bvh", tmp_path / "route.bvh", route=["m1", "m2"])
    back = _read_back(tmp_path / "route.bvh").to_kinect_v1()
    assert back.n_frames == len(clip) == rep["frames"]
    joints, ok = clip_joints(result, clip)
    d = np.linalg.norm(back.joints[ok] - joints[ok], axis=-1)
    assert float(np.median(d)) < 0.05  # one skeleton across two people's takes and their splices


def test_rig_of_a_nite_skeleton_leaves_out_the_joints_it_lacks(result):
    m = result.motions[0]
    present = np.array([i >= 0 for i in NITE.to_v1])
    assert not present.all()
    x = m.joints.copy()
    x[:, ~present] = 0.0  # absent joints carry nothing
    before = x.copy()
    rig = fit_rig(x, present, m.valid)
    assert np.array_equal(x, before)  # the input is not changed
    err = position_error(rig, m.joints, m.valid)
    assert err["median"] < 0.02 and err["count"] == int(m.valid.sum()) * int(present.sum())
    assert np.isfinite(rig.rotations).all() and np.allclose(np.linalg.det(rig.rotations), 1.0)


@pytest.mark.parametrize("kw, msg", [
    (dict(motion="m9"), "unknown motion id 'm9'"),
    (dict(route=[]), "the route is empty"),
    (dict(route=["m1", " "]), "the route is empty"),
    (dict(motion="m1", route=["m1"]), "either a motion or a route"),
])
def test_bad_requests_write_nothing(result, tmp_path, kw, msg):
    with pytest.raises(ValueError, match=msg):
        export_result(result, "bvh", tmp_path / "x.bvh", **kw)
    with pytest.raises(ValueError, match="unsupported export format 'fbx'"):
        export_result(result, "fbx", tmp_path / "x.fbx")
    assert list(tmp_path.iterdir()) == []


def _blender(blender: str, kind: str, path: Path) -> dict:
    out = path.with_suffix(".blender.json")
    proc = subprocess.run([blender, "-b", "--factory-startup", "--python-exit-code", "3", "--python", str(PROBE),
                           "--", kind, str(path), str(out)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0 and out.exists(), proc.stdout[-3000:] + proc.stderr[-3000:]
    return json.loads(out.read_text())


def test_blender_imports_the_bvh(result, tmp_path, blender):
    out = tmp_path / "m1.bvh"
    export_result(result, "bvh", out, motion="m1")
    info = _blender(blender, "bvh", out)
    F = result.motions[0].n_frames
    print(f"\nBlender BVH: {len(info['bones'])} bones, action frames {info['action_frames']}, {info['fps']:.2f} fps")
    assert info["armatures"] == 1 and info["bones"] == list(KINECT_V1_NAMES)
    (rng,) = info["action_frames"].values()
    assert rng == [1.0, float(F)] and info["fps"] == pytest.approx(30.0, abs=1e-3)
    # Blender poses the bones where our reader's forward kinematics puts the joints (its axes:
    # z up, y = -our z), and that is where the take's joints were (the round trip above)
    joints = _read_back(out).to_kinect_v1().joints
    m = result.motions[0]
    for f, heads in info["pose_heads"].items():
        for name, (bx, by, bz) in heads.items():
            j = KINECT_V1_NAMES.index(name)
            assert np.linalg.norm(np.array([bx, bz, -by]) - joints[int(f) - 1, j]) < 1e-3, (f, name)
            if m.valid[int(f) - 1]:
                assert np.linalg.norm(joints[int(f) - 1, j] - m.joints[int(f) - 1, j]) < 0.1, (f, name)
    hand = [np.array(h["HandLeft"]) for h in info["pose_heads"].values()]
    assert np.linalg.norm(hand[0] - hand[1]) > 0.05  # the arm moves between the two frames


def test_blender_imports_the_glb(result, tmp_path, blender):
    out = tmp_path / "graph.glb"
    rep = export_result(result, "glb", out)
    side = json.loads((tmp_path / "graph.statemachine.json").read_text())
    info = _blender(blender, "glb", out)
    print(f"\nBlender GLB: {len(info['bones'])} bones, {len(info['actions'])} actions {info['actions']}, meshes {info['meshes']}")
    assert info["armatures"] == 1 and sorted(info["bones"]) == sorted(KINECT_V1_NAMES)
    clips = rep["clips"]
    assert "motion_m1" in clips and "loop_m1" in clips and any(c.startswith("transition_") for c in clips)
    # Blender names an action "<clip>_<armature>"; every clip is there with its length
    fps_b = info["fps"]
    lengths = {c["name"]: c["frames"] for c in side["clips"]}
    for c in clips:
        (act,) = [a for a in info["actions"] if a.startswith(c + "_")]
        start, end = info["action_frames"][act]
        assert (end - start) / fps_b == pytest.approx((lengths[c] - 1) / 30.0, abs=0.05), c
    (mesh,) = info["meshes"]
    assert mesh["skinned"] and mesh["vertices"] == rep["vertices"] and mesh["groups"] >= 19


def test_state_machine_times_point_at_the_players_frames(result, tmp_path):
    export_result(result, "glb", tmp_path / "g.glb")
    sm = json.loads((tmp_path / "g.statemachine.json").read_text())
    states = {s["name"]: s for s in sm["states"]}
    fps = sm["fps"]
    assert sm["initial"] in states and states[sm["initial"]]["loop"]
    kinds = [t["kind"] for t in sm["transitions"]]
    assert kinds.count("transition") == len(result.transitions)
    for tr in sm["transitions"]:
        src, dst = states[tr["from"]], states[tr["to"]]
        if tr["kind"] != "transition":
            continue
        t = result.transitions[tr["index"]]
        n = int(result.transition_splices[tr["index"]].n)
        # leaving: the source clip's frame at exit_time is the first one the transition stands in for
        assert round(src["first_frame"] + tr["exit_time_s"] * fps) == t.from_frame - n + 1
        assert 0 <= tr["exit_time_s"] <= src["duration_s"] + 1e-9
        # landing: the target clip goes on at the first captured frame after the splice
        assert round(dst["first_frame"] + tr["entry_offset_s"] * fps) == t.to_frame + n
        assert tr["duration_s"] == pytest.approx(2 * n / fps)
        assert (tr["clip"] is None) == (n == 0)


def test_cli_export_says_what_is_wrong(real_graph_dir, tmp_path, capsys):
    from kinegraph.cli import main

    assert main(["export", str(real_graph_dir), "--format", "bvh", "--out", str(tmp_path / "a.bvh"), "--motion", "m5"]) == 2
    assert "unknown motion id 'm5'" in capsys.readouterr().err
    assert main(["export", str(real_graph_dir), "--format", "bvh", "--out", str(tmp_path / "a.bvh"), "--route", ","]) == 2
    assert "--route is empty" in capsys.readouterr().err
    assert main(["export", str(tmp_path), "--format", "glb", "--out", str(tmp_path / "a.glb")]) == 2
    assert "no graph.json" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
    assert main(["export", str(real_graph_dir), "--format", "bvh", "--out", str(tmp_path / "r.bvh"), "--route", "m2,m1"]) == 0
    out = capsys.readouterr().out
    assert "route_m2_m1" in out and "median" in out and (tmp_path / "r.bvh").is_file()


def test_a_bvh_input_exports_and_reads_back(tmp_path):
    """A mocap BVH (CMU 131_01, world coordinates, its own skeleton) built, exported and read back."""
    from kgtest import dataset_path
    from kinegraph.motion.io import load_motions
    from kinegraph.motion.params import preset
    from kinegraph.motion.pipeline import build_graph

    res = build_graph(load_motions(dataset_path("bvh", "cmu", "131_01.bvh")), preset("default"))
    rep = export_result(res, "bvh", tmp_path / "cmu.bvh", motion="m1")
    back = _read_back(tmp_path / "cmu.bvh").to_kinect_v1()
    m = res.motions[0]
    d = np.linalg.norm(back.joints[:, res.joint_masks[0]] - m.joints[:, res.joint_masks[0]], axis=-1)
    print(f"\nCMU 131_01: BVH round trip median {100 * np.median(d):.2f} cm, p95 {100 * np.percentile(d, 95):.2f} cm")
    assert back.n_frames == m.n_frames and np.median(d) < 0.02
    assert rep["position_error_m"]["median"] == pytest.approx(float(np.median(d)), abs=1e-4)
