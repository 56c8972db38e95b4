"""build_graph end to end: graph.json semantics, no mutation, progress/cancel, save/load, edits."""

import json

import numpy as np
import pytest

from kinegraph.motion.graph.align import fit_alignment
from kinegraph.motion.cancel import Cancelled
from kinegraph.motion.io.graph_json import check_graph_json
from kinegraph.motion.graph.playback import model_from_graph_json
from kinegraph.motion.params import preset, with_overrides
from kinegraph.motion.pipeline import GraphResult, apply_edits, build_graph
from kinegraph.motion.graph.transitions import find_transitions
from kinegraph.motion.types import Motion
from kinegraph.motion.synth.synthetic import demo_motions
from old_layout import save_old_layout


def _dm(A, B, p, q, N, aligned=False):
    """DistMotion (Eq. 2) of one pair, straight from the formula (after the floor transform of
    the two windows, Kovar et al., when ``aligned``)."""
    i = np.arange(1 - N, N + 1)
    a, b = A[p + i].astype(float), B[q + i].astype(float)
    if aligned:
        b = fit_alignment(a, b).apply(b).astype(float)
    return float(np.linalg.norm(a - b, axis=2).sum() / (2 * N))


@pytest.fixture(scope="module")
def motions():
    return demo_motions(0)


@pytest.fixture(scope="module")
def result(motions):
    return build_graph(motions, preset("default"))


def test_graph_json_semantics(result):
    g = result.to_json()
    check_graph_json(g)
    json.dumps(g, allow_nan=False)
    assert g["format"] == "kinegraph.graph/2" and g["fps"] == 30.0
    assert [m["id"] for m in g["motions"]] == ["m1", "m2", "m3", "m4"]
    N, n = result.params.window, result.params.splice.n
    model = model_from_graph_json(g)
    assert g["start"] == {"motion": "m1", "frame": g["motions"][0]["loop"]["start"]}
    for i, m in enumerate(g["motions"]):
        X, v = result.motions[i].joints, result.motions[i].valid
        assert m["frames"] == len(X) and m["range"] == [model.lo[i], model.hi[i]]
        lp = m["loop"]
        assert lp is not None and lp["start"] < lp["end"] and lp["n"] == n and lp["alignment"] is None
        assert m["range"][0] <= lp["start"] and lp["end"] <= m["range"][1]
        # the loop pair is (start - 1, end): after frame end the player shows start
        assert abs(_dm(X, X, lp["start"] - 1, lp["end"], N) - lp["cost"]) < 1e-4
        assert g["splices"]["items"][lp["splice"]]["replaces"] == [
            [m["id"], lp["end"] - 1], [m["id"], lp["end"]], [m["id"], lp["start"]], [m["id"], lp["start"] + 1]]
    assert g["transitions"]
    thr = result.params.transitions.max_cost_per_joint
    for t in g["transitions"]:
        a, b = result.index(t["from"]), result.index(t["to"])
        A, B = result.motions[a], result.motions[b]
        # floor alignment is on by default: the cost is of the aligned windows
        assert abs(_dm(A.joints, B.joints, t["from_frame"], t["to_frame"] - 1, N, aligned=True) - t["cost"]) < 1e-4
        assert t["alignment"] is not None and abs(t["cost_per_joint"] - t["cost"] / 20) < 1e-6
        # inside the ranges the search uses (docs/graph-json.md "Playback")
        (l0, l1), (d0, d1) = g["motions"][a]["analysis"]["leave"], g["motions"][b]["analysis"]["land"]
        if t["skip"]:  # within one motion: lands on toward the exits, no later than the last place to leave
            assert a == b and not t["synthesized"] and t["bridge"] is None
            assert l0 <= t["from_frame"] <= l1 and d0 <= t["to_frame"] <= l1
            assert t["n"] == n and t["cost_per_joint"] <= thr
        elif not t["synthesized"]:
            assert l0 <= t["from_frame"] <= l1 and d0 <= t["to_frame"] <= d1
            assert t["n"] == n and t["cost_per_joint"] <= thr and t["bridge"] is None
        else:
            assert t["n"] > n and t["bridge"] in ("join", "shortcut")
        la, lb = g["motions"][a]["loop"], g["motions"][b]["loop"]
        assert t["leaves"] == ("loop" if la["start"] <= t["from_frame"] <= la["end"] else "after-loop" if t["from_frame"] > la["end"] else "before-loop")
        assert t["lands"] == ("loop" if lb["start"] <= t["to_frame"] <= lb["end"] else "after-loop" if t["to_frame"] > lb["end"] else "before-loop")
        assert {"seam_jerk_before", "seam_jerk_after"} <= set(t["quality"])
        assert g["splices"]["items"][t["splice"]]["n"] == t["n"]
    q = g["quality"]
    assert q["seam_jerk"]["after_median"] < q["seam_jerk"]["before_median"]
    assert 0.0 <= q["reachability"] <= 1.0 and q["reachability"] == g["health"]["reachability"]
    assert q["loop_latency_median_s"] >= q["latency_median_s"] > 0 and q["oneshot_latency_median_s"] is None
    assert len(q["latency"]) == 12 and all({"median_s", "worst_s", "loop_median_s", "loop_worst_s", "via"} <= set(x) for x in q["latency"])
    assert g["health"]["bridges"] == [k for k, t in enumerate(g["transitions"]) if t["synthesized"]]
    assert g["params"]["name"] == "default"


def test_a_graph_json_of_format_1_is_read_and_played_by_the_2_rules(result, tmp_path):
    """A version stored before format /2 (one splice width, transitions inside the loops, splices.npz
    of shape (S, 2n, 20, 3)) loads, edits and encodes as before."""
    plain = build_graph(list(result.motions)[:3], with_overrides(preset("default"), {
        "align.enabled": "false", "transitions.leave_after_loop_s": "0", "transitions.land_before_loop_s": "0",
        "bridges.enabled": "false"}))
    d = tmp_path / "v1"
    save_old_layout(plain, d)  # /1 results were stored in the earlier layout (splices.npz, skeletons.npz)
    g = json.loads((d / "graph.json").read_text())
    g["format"] = "kinegraph.graph/1"
    g.pop("start")
    for m in g["motions"]:
        m.pop("range")
        if m["loop"]:
            m["loop"].pop("n"), m["loop"].pop("alignment")
    for t in g["transitions"]:
        for k in ("n", "synthesized", "bridge", "leaves", "lands", "cost_per_joint"):
            t.pop(k)
    for it in g["splices"]["items"]:
        it.pop("n")
    (d / "graph.json").write_text(json.dumps(g))
    with np.load(d / "splices.npz") as z:
        S, n = len(z["offsets"]) - 1, plain.params.splice.n
        np.savez_compressed(d / "splices.npz", joints=z["joints"].reshape(S, 2 * n, 20, 3), motion=z["motion"].reshape(S, 2 * n),
                            frame=z["frame"].reshape(S, 2 * n))
    back = GraphResult.load(d)
    assert [t.n for t in back.transitions] == [plain.params.splice.n] * len(plain.transitions)
    assert not any(t.synthesized for t in back.transitions)
    for a, b in zip(back.splices(), plain.splices()):
        np.testing.assert_allclose(a.joints, b.joints)
    model = model_from_graph_json(g)
    again = back.playback_model()
    assert (model.lo, model.hi, model.start) == (again.lo, again.hi, again.start)
    assert back.to_json()["format"] == "kinegraph.graph/2"
    lat, lat2 = model.latency(30.0), plain.playback_model().latency(30.0)
    assert lat == lat2  # the same graph plays the same under either reading


def test_inputs_are_never_changed(motions):
    before = [(m.joints.copy(), m.valid.copy(), m.joint_conf.copy(), m.timestamps_us.copy()) for m in motions]
    excluded = [np.zeros(m.n_frames, bool) for m in motions]
    build_graph(motions, preset("paper"), excluded=excluded)
    for m, (j, v, c, t) in zip(motions, before):
        np.testing.assert_array_equal(m.joints, j)
        np.testing.assert_array_equal(m.valid, v)
        np.testing.assert_array_equal(m.joint_conf, c)
        np.testing.assert_array_equal(m.timestamps_us, t)
    assert not any(e.any() for e in excluded)


def test_excluded_frames_end_no_edge(motions, result):
    lp = result.loops[0]
    ex = [np.zeros(m.n_frames, bool) for m in motions]
    ex[0][lp.p - 5 : lp.p + 6] = True
    ex[0][lp.q - 5 : lp.q + 6] = True
    for t in result.transitions:
        if t.source == 0:
            ex[0][t.p] = True
    r = build_graph(motions, preset("default"), excluded=ex)
    lp2 = r.loops[0]
    assert lp2 is not None and not ex[0][lp2.p] and not ex[0][lp2.q]
    for t in r.transitions:
        if t.source == 0:
            assert not ex[0][t.p]
        if t.target == 0:
            assert not ex[0][t.q]
    with pytest.raises(ValueError, match="excluded"):
        build_graph(motions, preset("default"), excluded=ex[:2])


def test_progress_and_cancel(motions):
    seen = []
    build_graph(motions[:2], preset("default"), progress=lambda s, f: seen.append((s, f)))
    fr = [f for _, f in seen]
    assert fr == sorted(fr) and fr[-1] == 1.0
    assert {"prepare", "loops", "transitions", "splices", "quality", "health"} <= {s for s, _ in seen}
    calls = []

    def cancel():
        calls.append(1)
        return len(calls) > 3

    with pytest.raises(Cancelled):
        build_graph(motions, preset("default"), cancel=cancel)
    with pytest.raises(Cancelled, match="during"):  # the search's own check: no partial list handed on
        find_transitions([m.joints for m in motions], [m.valid for m in motions], [m.valid for m in motions],
                         [None] * len(motions), np.ones((len(motions), 20), bool), preset("default"), cancel=lambda: True)


def test_bad_input_is_refused(motions):
    with pytest.raises(ValueError, match="at least one motion"):
        build_graph([], preset("default"))
    with pytest.raises(TypeError, match="Motion"):
        build_graph([np.zeros((10, 20, 3))], preset("default"))
    with pytest.raises(ValueError, match="unique"):
        build_graph(motions[:2], preset("default"), ids=["x", "x"])
    r = build_graph(motions[:2], preset("default"), ids=["raise", "squat"])
    assert r.ids == ("raise", "squat")


def test_save_and_load_round_trip(result, tmp_path):
    result.save(tmp_path / "g")
    assert {p.name for p in (tmp_path / "g").iterdir()} == {"graph.json", "graph.npz"}  # one arrays file
    g = json.loads((tmp_path / "g" / "graph.json").read_text())
    assert g["splices"]["file"] == "graph.npz"
    back = GraphResult.load(tmp_path / "g")
    assert back.to_json() == result.to_json()
    # a folder of the earlier layout (graph.json, splices.npz, skeletons.npz) reads to the same graph
    save_old_layout(result, tmp_path / "old")
    old = GraphResult.load(tmp_path / "old")
    assert old.to_json() == result.to_json()
    for a, b in zip(old.splices(), result.splices()):
        np.testing.assert_array_equal(a.joints, b.joints)
        np.testing.assert_array_equal(a.replaced, b.replaced)
    for a, b in zip(old.motions, result.motions):
        np.testing.assert_array_equal(a.joints, b.joints)
        np.testing.assert_array_equal(a.timestamps_us, b.timestamps_us)
    # saving into it again leaves the one layout: the old files go once the new graph.json is in place
    old.save(tmp_path / "old")
    assert {p.name for p in (tmp_path / "old").iterdir()} == {"graph.json", "graph.npz"}
    assert GraphResult.load(tmp_path / "old").to_json() == result.to_json()
    for a, b in zip(back.splices(), result.splices()):
        assert a.n == b.n
        np.testing.assert_allclose(a.joints, b.joints)
        np.testing.assert_array_equal(a.replaced, b.replaced)
    assert [(t.n, t.synthesized, t.purpose) for t in back.transitions] == [(t.n, t.synthesized, t.purpose) for t in result.transitions]


def _edges(r):
    return [{"from": r.ids[t.source], "to": r.ids[t.target], "from_frame": t.from_frame, "to_frame": t.to_frame} for t in r.transitions]


def test_apply_edits_resplices_only_what_changed(result):
    edges = _edges(result)
    N, n = result.params.window, result.params.splice.n

    def ok(motion, frame):  # DistMotion window and splice frames tracked
        v = result.motions[motion].valid
        return v[frame - max(N, 2 * n) : frame + N + 2 * n + 2].all()

    src = result.transitions[0].source
    d = next(d for d in (-1, 1, -2, 2, -3, 3, -4, 4, -5, 5, -6, 6, -7, 7, -8, 8) if ok(src, edges[0]["from_frame"] + d))
    moved = dict(edges[0], from_frame=edges[0]["from_frame"] + d)
    lp = result.loops[1]
    s = next(s for s in sorted(range(lp.start - 8, lp.start + 9), key=lambda x: abs(x - lp.start)) if s != lp.start and ok(1, s - 1) and ok(1, s))
    new = apply_edits(result, loops={"m2": (s, lp.end)}, transitions=[moved] + edges[2:])
    assert new.loops[1].start == s and new.loops[1].end == lp.end
    assert new.loop_splices[1] is not result.loop_splices[1]
    assert new.loop_splices[1].to_frame == s
    for i in (0, 2, 3):
        assert new.loop_splices[i] is result.loop_splices[i]
    assert new.transition_splices[0] is not result.transition_splices[0]
    assert new.transition_splices[0].from_frame == edges[0]["from_frame"] + d
    for k in range(1, len(new.transitions)):
        assert new.transition_splices[k] is result.transition_splices[k + 1]
    assert len(new.transitions) == len(result.transitions) - 1
    assert result.loops[1] is lp  # the input result is unchanged
    with pytest.raises(Cancelled, match="re-splicing"):  # hand edits stop on a cancel too
        apply_edits(result, loops={"m2": (s, lp.end)}, cancel=lambda: True)
    # removing a loop and the quality/health are recomputed
    gone = apply_edits(result, loops={"m3": None})
    assert gone.loops[2] is None and any("m3 has no loop" in w for w in gone.health.warnings)


def test_apply_edits_rejects_bad_frames(result):
    F = result.motions[0].n_frames
    with pytest.raises(ValueError, match="start < end"):
        apply_edits(result, loops={"m1": (50, 40)})
    with pytest.raises(ValueError, match="frames"):
        apply_edits(result, loops={"m1": (10, F + 5)})
    with pytest.raises(ValueError, match="unknown motion id"):
        apply_edits(result, loops={"m9": (10, 50)})
    with pytest.raises(ValueError, match="to_frame"):
        apply_edits(result, transitions=[{"from": "m1", "to": "m2", "from_frame": 100, "to_frame": 10_000}])
    with pytest.raises(ValueError, match="not defined|splice"):
        apply_edits(result, transitions=[{"from": "m1", "to": "m2", "from_frame": 1, "to_frame": 100}])
    with pytest.raises(ValueError, match="lacks"):
        apply_edits(result, transitions=[{"from": "m1", "to": "m2"}])
    with pytest.raises(TypeError, match="whole frame"):
        apply_edits(result, loops={"m1": (10.5, 80)})


def test_paper_preset_reports_what_the_literal_method_does(motions):
    r = build_graph(motions, preset("paper"))
    assert all(lp is not None and lp.length == 30 for lp in r.loops)  # hugs the 1 s minimum
    assert max(sum(1 for t in r.transitions if (t.source, t.target) == (a, b)) for a in range(4) for b in range(4)) <= 1
    r2 = build_graph(motions, with_overrides(preset("paper"), {"splice.n": "0"}))
    assert all(s.joints.shape[0] == 0 for s in r2.splices())


def test_graph_json_checker_names_the_broken_field(result):
    import copy

    g = result.to_json()
    for mutate, words in [
        (lambda d: d.update(format="other/1"), "format"),
        (lambda d: d["motions"][0]["loop"].update(start=d["motions"][0]["loop"]["end"]), r"motions\[0\].loop"),
        (lambda d: d["transitions"][0].update(to="nobody"), "not a motion id"),
        (lambda d: d["transitions"][0].update(from_frame=10**6), "outside the motions"),
        (lambda d: d["motions"][1].update(id="m1"), "appears twice"),
    ]:
        bad = copy.deepcopy(g)
        mutate(bad)
        with pytest.raises(ValueError, match=words):
            check_graph_json(bad)


def test_edited_transition_gets_a_floor_alignment(motions):
    from kinegraph.motion.synth.synthetic import synthetic_motion

    a = synthetic_motion("squat", reps=3, period_s=3.0, fps=30, seed=1, noise=False)
    b = synthetic_motion("squat", reps=3, period_s=3.0, fps=30, seed=2, noise=False, position=(0.4, 0.0, 3.0))
    r = build_graph([a, b], preset("default"))
    lb = r.loops[1]
    new = apply_edits(r, transitions=[{"from": "m1", "to": "m2", "from_frame": 20, "to_frame": 21}])
    t = new.transitions[0]
    assert t.alignment is not None and abs(t.alignment.translation[0] + 0.4) < 0.05
    assert t.cost < 0.05 * 20  # same standing pose once aligned
    assert new.loops[1] is lb


def test_a_motion_too_short_for_any_edge_is_refused_by_name_and_one_just_long_enough_builds(motions):
    P = preset("default")
    need = 2 * P.window + 2 * (2 * P.splice.n + 1)
    long, m = motions[0], motions[1]
    short = Motion.from_joints(m.joints[: need - 1], m.fps, name="blink", joint_set=m.joint_set)
    just = Motion.from_joints(m.joints[:need], m.fps, name="just", joint_set=m.joint_set)
    with pytest.raises(ValueError, match=rf"m2 \('blink'\) has {need - 1} frames.*at least {need}.*leave it out"):
        build_graph([long, short], P)
    r = build_graph([long, just], P)  # the short motion's windows are cut at its ends, nothing breaks
    assert len(r.motions) == 2


def test_window_sums_of_a_motion_shorter_than_the_window():
    from kinegraph.motion.graph.align import _window_sums

    for F in (1, 2, 3, 7, 12):
        C = np.random.default_rng(F).normal(size=(F, 4))
        s = C.sum(axis=1)
        ref = np.array([s[max(0, f + 1 - 5) : min(F, f + 6)].sum() for f in range(F)])
        np.testing.assert_allclose(_window_sums(C, 5), ref)
