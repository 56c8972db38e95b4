"""Chamfer distance, shape gap at junctions before/after deformation, fit summaries (DESIGN.md 5)."""

from __future__ import annotations

import numpy as np
import pytest

from kinegraph.motion import Motion
from kinegraph.motion.clouds.cloud_metrics import chamfer, chamfer_reference, fit_summary, junction_clouds, shape_gap, summarize
from kinegraph.motion.clouds.deform_splices import deform_splices
from kinegraph.motion.params import DeformParams
from kinegraph.motion.graph.splice import make_splice
from bodies import arms_skeleton, capsule_motion


def arm_motion(arms: np.ndarray, n=1500, seed=0, name="m", colors=False) -> Motion:
    """Capsule clouds around the ``bodies.ADULT`` skeleton lifting both arms ``arms[f]`` radians from hanging."""
    joints = np.stack([arms_skeleton(a) for a in arms]).astype(np.float32)
    return capsule_motion(joints, n, seed, name=name, colors=colors)


def test_chamfer_is_symmetric_zero_on_itself_and_metres_on_a_shift():
    rng = np.random.default_rng(0)
    a = rng.uniform(0, 0.2, size=(800, 3)).astype(np.float32)
    assert chamfer(a, a) == 0.0
    far = a + np.array([5.0, 0, 0], np.float32)
    assert chamfer(a, far) == pytest.approx(chamfer(far, a))
    assert 4.0 < chamfer(a, far) < 5.0
    assert np.isnan(chamfer(a, a[:0]))
    with pytest.raises(ValueError, match="shape"):
        chamfer(a[:, :2], a)


def test_reference_is_the_median_step_between_captured_frames():
    arms = 0.6 + 0.4 * np.sin(np.arange(30) / 30 * 2 * np.pi)
    m = arm_motion(arms, n=400)
    ref = chamfer_reference([m], pairs_per_motion=100, max_points=0)
    steps = [chamfer(m.cloud(f), m.cloud(f + 1), max_points=0) for f in range(29)]
    assert ref == pytest.approx(np.median(steps))
    assert np.isnan(chamfer_reference([Motion.from_joints(m.joints, 30)]))


def _junction(deform: bool):
    """A transition from A to B where B's arms are 0.5 rad higher: a visible jump in shape."""
    t = np.arange(60)
    A = arm_motion(0.5 + 0.3 * np.sin(t / 60 * 4 * np.pi), seed=1, name="A", colors=True)
    B = arm_motion(1.0 + 0.3 * np.sin(t / 60 * 4 * np.pi), seed=2, name="B", colors=True)
    sp = make_splice(0, A.joints, A.valid, 30, 1, B.joints, B.valid, 31, 2)
    return [A, B], sp


def test_deformation_lowers_the_shape_gap_at_a_junction():
    motions, sp = _junction(True)
    before_pts = [m.points.copy() for m in motions]
    out = deform_splices(motions, [sp], DeformParams())
    assert all(np.array_equal(m.points, b) for m, b in zip(motions, before_pts)), "input clouds were modified"
    sc = out[0]
    assert len(sc.offsets) == 5
    for k, (mi, f) in enumerate(sp.replaced):
        assert len(sc.cloud(k)) == len(motions[mi].cloud(f))
        assert np.array_equal(sc.colors[sc.offsets[k]:sc.offsets[k + 1]], motions[mi].cloud_colors(f))
    assert all(r.handle_residual_mean < 0.01 for r in sc.reports)
    ref = chamfer_reference(motions)
    gap_before = shape_gap(junction_clouds(motions, sp), ref)
    gap_after = shape_gap(junction_clouds(motions, sp, sc.clouds), ref)
    assert gap_before > 2.0  # the jump is several ordinary steps
    assert gap_after < 0.6 * gap_before


def test_a_captured_frame_two_splices_replace_is_deformed_for_each_as_if_alone():
    # deform_splices sets a captured frame's deformation graph up once for every splice that
    # replaces it; each splice's clouds and reports are still the ones it gets on its own
    motions, sp = _junction(True)
    A, B = motions
    other = make_splice(0, A.joints, A.valid, 31, 1, B.joints, B.valid, 33, 2)  # shares A's frames 30-31
    shared = {tuple(r) for r in np.asarray(sp.replaced)} & {tuple(r) for r in np.asarray(other.replaced)}
    assert shared, "the two splices must replace a captured frame in common"
    both = deform_splices(motions, [sp, other], DeformParams())
    for i, alone in enumerate((deform_splices(motions, [sp], DeformParams())[0], deform_splices(motions, [other], DeformParams())[0])):
        assert np.array_equal(both[i].points, alone.points) and np.array_equal(both[i].offsets, alone.offsets)
        assert [r.to_json() for r in both[i].reports] == [r.to_json() for r in alone.reports]
    # and the frames they share were asked to go to different places, so sharing is not copying
    k0 = [tuple(r) for r in np.asarray(sp.replaced)].index(sorted(shared)[0])
    k1 = [tuple(r) for r in np.asarray(other.replaced)].index(sorted(shared)[0])
    assert not np.array_equal(both[0].cloud(k0), both[1].cloud(k1))


def test_deformation_and_junction_figures_give_mapped_pages_back_as_they_go(monkeypatch):
    # streamed clouds: the pages of the frames read go back every RELEASE_EVERY frames (and every
    # 32 junctions), not only when the stage ends
    from kinegraph.motion.clouds import cloud_metrics, deform_splices as ds

    motions, sp = _junction(True)
    A, B = motions
    splices = [sp] + [make_splice(0, A.joints, A.valid, 10 + i, 1, B.joints, B.valid, 11 + i, 2) for i in range(1, 40)]
    released = []
    monkeypatch.setattr(ds, "RELEASE_EVERY", 3)
    monkeypatch.setattr(ds, "release", lambda m: released.append(m.name))
    clouds = ds.deform_splices(motions, splices, DeformParams())
    frames = len({tuple(r) for s in splices for r in np.asarray(s.replaced)})
    assert len(released) >= frames // 3 and set(released) == {"A", "B"}
    released.clear()
    monkeypatch.setattr(cloud_metrics, "release", lambda m: released.append(m.name))
    cloud_metrics.chamfer_reference(motions)
    assert released == ["A", "B"]  # each motion's pages once its pairs are measured
    released.clear()
    monkeypatch.setattr(cloud_metrics, "chamfer_reference", lambda *a, **k: 0.01)
    cloud_metrics.cloud_quality(motions, None, splices, clouds, [None, None])
    assert len(released) >= 2 and set(released) == {"A", "B"}  # the junctions', every 32


def test_splices_touching_motions_without_clouds_get_no_clouds():
    motions, sp = _junction(True)
    bare = Motion.from_joints(motions[1].joints, 30, name="bare")
    out = deform_splices([motions[0], bare], [sp])
    assert out == [None]


def test_junction_clouds_map_the_target_side_through_the_alignment():
    motions, sp = _junction(False)

    class Shift:
        def apply(self, x):
            return np.asarray(x) + np.array([1.0, 0.0, 0.0])

    from dataclasses import replace
    shown = junction_clouds(motions, replace(sp, alignment=Shift()))
    plain = junction_clouds(motions, sp)
    assert np.allclose(shown[0], plain[0]) and np.allclose(shown[2], plain[2])
    assert np.allclose(shown[3], plain[3] + [1.0, 0, 0]) and np.allclose(shown[5], plain[5] + [1.0, 0, 0])


def test_fit_summary_and_summarize():
    s = fit_summary(np.array([0.05, 0.07, np.nan, 0.2]), threshold=0.1)
    assert s["frames"] == 3 and s["above_share"] == pytest.approx(1 / 3) and s["median"] == pytest.approx(0.07)
    assert summarize([1.0, np.nan, 3.0]) == {"count": 2, "median": 2.0, "mean": 2.0, "max": 3.0}
    assert summarize([])["count"] == 0


def test_build_graph_repairs_deforms_and_saves_clouds_and_skips_motions_without_clouds(tmp_path):
    import json

    from kinegraph.motion.params import preset
    from kinegraph.motion.pipeline import build_graph

    t = np.arange(200)
    A = arm_motion(0.6 + 0.4 * np.sin(t / 40 * 2 * np.pi), n=300, seed=1, name="A", colors=True)
    B = arm_motion(0.7 + 0.4 * np.sin(t / 30 * 2 * np.pi), n=300, seed=2, name="B")
    joints = A.joints.copy()
    joints[50] += np.array([0.0, 0.0, 0.5], np.float32)  # one skeleton far behind its cloud
    A = A.replace(joints=joints)
    C = Motion.from_joints(B.joints, 30, name="C")  # skeleton only
    r = build_graph([A, B, C], preset("default"))
    assert r.repair.motions[0].replaced[50] and r.repair.motions[2] is None
    assert np.abs(r.motions[0].joints[50] - joints[50]).max() > 0.3  # the graph uses the repaired skeleton
    sps = r.splices()
    assert len(r.spliced_clouds) == len(sps)
    for s, c in zip(sps, r.spliced_clouds):
        touches_c = 2 in set(np.asarray(s.replaced)[:, 0].tolist())
        assert (c is None) == touches_c
    r.save(tmp_path)
    g = json.loads((tmp_path / "graph.json").read_text())
    assert g["clouds"]["splices"] == [k for k, c in enumerate(r.spliced_clouds) if c is not None]
    assert g["quality"]["clouds"]["shape_gap_before"]["count"] == len(g["clouds"]["splices"])
    with np.load(tmp_path / g["clouds"]["file"]) as z:
        k = g["clouds"]["splices"][0]
        assert np.array_equal(z[f"cloud_points_{k}"], r.spliced_clouds[k].points)
        assert len(z[f"cloud_offsets_{k}"]) == 2 * r.params.splice.n + 1
    # read back: the deformed clouds come with the graph; edits keep unchanged splices' clouds
    from dataclasses import replace

    from kinegraph.motion.pipeline import GraphResult, apply_edits

    back = GraphResult.load(tmp_path)
    assert len(back.spliced_clouds) == len(sps)
    for a, b in zip(r.spliced_clouds, back.spliced_clouds):
        assert (a is None) == (b is None) and (a is None or np.array_equal(a.points, b.points))
        # the deformation reports come back too (the cloud figures of an edit are over all splices)
        assert a is None or [x.to_json() if x else None for x in a.reports] == [x.to_json() if x else None for x in b.reports]
    # so does the repair report, per frame
    assert back.repair.to_json() == r.repair.to_json()
    for a, b in zip(r.repair.motions, back.repair.motions):
        assert (a is None) == (b is None)
        if a is not None:
            for name in ("fit_before", "fit_after", "replaced", "excluded", "exemplar", "threshold", "interpolated"):
                np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    # a folder of the earlier layout (spliced_clouds.npz beside splices.npz and skeletons.npz) loads its clouds
    from old_layout import save_old_layout

    save_old_layout(r, tmp_path / "old")
    old = GraphResult.load(tmp_path / "old")
    # all but the repair report, of which the old layout kept only graph.json's summary (no per-frame figures)
    assert old.repair is None and old.to_json()["clouds"]["repair"] is None
    assert {k: v for k, v in old.to_json().items() if k != "clouds"} == {k: v for k, v in r.to_json().items() if k != "clouds"}
    assert old.to_json()["clouds"]["splices"] == r.to_json()["clouds"]["splices"]
    for a, b in zip(r.spliced_clouds, old.spliced_clouds):
        assert (a is None) == (b is None) and (a is None or (np.array_equal(a.points, b.points) and np.array_equal(a.colors, b.colors)
                                                              if a.colors is not None else np.array_equal(a.points, b.points)))
    with_clouds = replace(back, motions=tuple(m.replace(points=o.points, point_offsets=o.point_offsets, colors=o.colors)
                                              for m, o in zip(back.motions, r.motions)))
    lp = r.loops[0]
    edited = apply_edits(with_clouds, loops={"m1": (lp.start + 3, lp.end)})
    new_sp = edited.splices()
    assert len(edited.spliced_clouds) == len(new_sp)
    assert edited.spliced_clouds[0] is not None and not np.array_equal(edited.spliced_clouds[0].points, r.spliced_clouds[0].points)
    assert all(e is b for e, b in zip(edited.spliced_clouds[1:], back.spliced_clouds[1:]))
    assert "clouds" in edited.quality and "shape_gap_after" in (edited.loop_quality[0] or {})

    off = build_graph([A, B, C], replace(preset("default"), deform=DeformParams(enabled=False)))
    assert all(c is None for c in off.spliced_clouds)
    assert off.quality["clouds"]["shape_gap_before"]["count"] > 0 and off.quality["clouds"]["shape_gap_after"]["count"] == 0


def test_frames_with_empty_clouds_do_not_break_the_build(tmp_path):
    from kinegraph.motion.params import preset
    from kinegraph.motion.pipeline import build_graph

    t = np.arange(200)
    A = arm_motion(0.6 + 0.4 * np.sin(t / 40 * 2 * np.pi), n=200, seed=1, name="A")
    cnt = np.diff(A.point_offsets).copy()
    keep = np.ones(len(A.points), bool)
    for f in range(0, 200, 3):  # every third frame lost its cloud (sensor dropout)
        keep[A.point_offsets[f]:A.point_offsets[f + 1]] = False
        cnt[f] = 0
    A = A.replace(points=A.points[keep], point_offsets=np.concatenate([[0], np.cumsum(cnt)]).astype(np.int64))
    B = arm_motion(0.7 + 0.4 * np.sin(t / 30 * 2 * np.pi), n=200, seed=2, name="B")
    r = build_graph([A, B], preset("default"))
    assert np.isnan(r.repair.motions[0].fit_before[::3]).all() and not r.repair.motions[0].excluded[::3].any()
    for s, c in zip(r.splices(), r.spliced_clouds):
        for k, (mi, f) in enumerate(np.asarray(s.replaced)):
            assert len(c.cloud(k)) == len(r.motions[mi].cloud(f))
    r.save(tmp_path)  # graph.json holds no NaN (json.dumps(allow_nan=False))


def test_a_loaded_result_of_resampled_motions_gets_its_captured_clouds_back_frame_by_frame(tmp_path):
    """Motions captured at 60 fps, graph at 30: the stored result keeps which captured frame each
    prepared frame shows, so the clouds that go back are exactly the ones the build used (before,
    they were put back only where nothing had been resampled)."""
    from kinegraph.motion.params import preset
    from kinegraph.motion.pipeline import build_graph
    from kinegraph.motion.result import GraphResult

    t = np.arange(400)
    takes = []
    for seed, period in ((1, 80), (2, 60)):
        m = arm_motion(0.6 + 0.4 * np.sin(t / period * 2 * np.pi), n=300, seed=seed, name=f"take {seed}", colors=seed == 1)
        takes.append(m.replace(fps=60.0, timestamps_us=np.round(np.arange(m.n_frames) * 1e6 / 60.0).astype(np.int64)))
    r = build_graph(takes, preset("default"))
    assert [m.n_frames for m in r.motions] == [200, 200] and all(s is not None for s in r.source_frames)
    r.save(tmp_path)
    back = GraphResult.load(tmp_path)
    assert all(m.points is None for m in back.motions)
    for a, b in zip(r.source_frames, back.source_frames):
        np.testing.assert_array_equal(a, b)
    full, notes = back.with_captured_clouds(takes)
    assert notes == []
    for a, b in zip(full.motions, r.motions):
        np.testing.assert_array_equal(a.point_offsets, b.point_offsets)
        np.testing.assert_array_equal(a.points, b.points)
        assert (a.colors is None) == (b.colors is None) and (a.colors is None or np.array_equal(a.colors, b.colors))
    # without the stored frames (an earlier folder) they are recomputed from the captured motion, as the build chose them
    from dataclasses import replace

    again, notes = replace(back, source_frames=()).with_captured_clouds(takes)
    assert notes == [] and all(np.array_equal(a.points, b.points) for a, b in zip(again.motions, r.motions))
    # a motion that does not match is left without clouds, and said so
    short = takes[1].replace(joints=takes[1].joints[:300], joint_conf=takes[1].joint_conf[:300], valid=takes[1].valid[:300],
                             timestamps_us=takes[1].timestamps_us[:300], points=takes[1].points[: takes[1].point_offsets[300]],
                             point_offsets=takes[1].point_offsets[:301])
    part, notes = replace(back, source_frames=()).with_captured_clouds([takes[0], short])
    assert part.motions[0].points is not None and part.motions[1].points is None and len(notes) == 1
