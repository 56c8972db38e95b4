"""The graph on real Kinect recordings (../shared/datasets): loops hold the activity, transitions
connect the exercises, floor alignment joins the lunge captured a step away.

Figures printed here (run with -s) are the ones reported in backend/docs/method.md.
"""

import numpy as np
import pytest
from scipy.signal import find_peaks

from kgtest import dataset_path
from kinegraph.motion.graph.activity import joint_speed
from kinegraph.motion.io import load_motions
from kinegraph.motion.graph.loops import find_loop
from kinegraph.motion.params import preset, with_overrides
from kinegraph.motion.pipeline import build_graph
from kinegraph.motion.graph.playback import model_of

KG = ("06-Raise-your-arm", "10-Put-your-hands-on-your-hips-and-lean", "12-Put-your-hands-on-your-hips-and-twist",
      "13-Touch-your-toes", "14-Do-a-forward-lunge", "15-Lift-your-leg", "17-Walk-in-place", "19-Run-in-place",
      "23-Do-two-jumping-jacks")


def _hand_height(m):
    j = m.joints.astype(float)
    h = (j[:, 7, 1] + j[:, 11, 1]) / 2
    return np.convolve(h, np.ones(5) / 5, mode="same")


@pytest.mark.parametrize("take", ["P1_1_1_p06.csv", "P1_1_1_p19.csv"])
def test_msrc12_default_loop_spans_whole_arm_lifts(take):
    m = load_motions(dataset_path("kinect_v1", "msrc12", take))[0]
    hand = _hand_height(m)
    peaks, _ = find_peaks(hand, prominence=0.4)
    period = float(np.median(np.diff(peaks)))  # measured independently of the loop search
    assert len(peaks) >= 8 and 70 <= period <= 130
    lp = find_loop(m.joints, m.valid, preset("default")).loop
    assert lp is not None
    k = max(1, round(lp.length / period))
    assert abs(lp.length - k * period) <= 0.15 * k * period
    # inside the active part: between the first and last lift, holding at least one lift
    assert peaks[0] - period / 2 <= lp.start and lp.end <= peaks[-1] + period / 2
    assert ((peaks >= lp.start) & (peaks <= lp.end)).any()
    # the paper's literal Eq. 3 for comparison: the shortest loop allowed, with the arms down
    paper = find_loop(m.joints, m.valid, preset("paper")).loop
    rest, top = np.percentile(hand[m.valid], 10), np.percentile(hand[m.valid], 95)
    assert paper.length == 30
    assert hand[paper.start : paper.end + 1].max() < rest + 0.3 * (top - rest)
    print(f"\n{take}: period {period:.0f} (hand peaks); default loop {lp.start}..{lp.end} ({lp.length} frames, "
          f"cost {lp.cost:.3f}); paper loop {paper.start}..{paper.end} ({paper.length} frames, cost {paper.cost:.3f})")


def _kindergator(person="p577"):
    return [load_motions(next(dataset_path("kinect_v1", "kindergator").glob(f"POSE-{person}_{k}*.csv")))[0] for k in KG]


@pytest.fixture(scope="module")
def p577():
    return _kindergator()


@pytest.fixture(scope="module")
def graphs(p577):
    aligned = build_graph(p577, preset("default"))  # floor alignment is on by default
    plain = build_graph(p577, with_overrides(preset("default"), {"align.enabled": "false"}))
    return plain, aligned


@pytest.fixture(scope="module")
def p565():
    return _kindergator("p565")


def _signal(m, kind):
    j = m.joints.astype(float)
    if kind == "hands":
        return (j[:, 7, 1] + j[:, 11, 1]) / 2 - j[:, 0, 1]
    if kind == "twist":  # yaw of the shoulder line
        d = j[:, 8] - j[:, 4]
        return np.arctan2(d[:, 2], d[:, 0])
    return j[:, 13, 1] - j[:, 17, 1]  # knees: left minus right knee height


@pytest.mark.parametrize("index, kind", [(2, "twist"), (6, "knees"), (7, "knees"), (8, "hands")])
def test_kindergator_repeated_exercises_loop_their_movement(graphs, index, kind):
    r = graphs[0]
    m, lp, a = r.motions[index], r.loops[index], r.analysis[index]
    assert lp is not None, f"{m.name}: {a['no_loop_reason']}"
    s = _signal(m, kind)
    a0, a1 = a["active"]
    assert a0 <= lp.start and lp.end <= a1
    # the loop sweeps a good part of the exercise's own movement signal ...
    assert np.ptp(s[lp.start : lp.end + 1]) >= 0.4 * np.ptp(s[a0 : a1 + 1])
    # ... and moves at least half as much per frame as the take's active part
    speed = joint_speed(m.joints, m.valid)
    assert speed[lp.start + 1 : lp.end + 1].mean() >= 0.5 * speed[a0 + 1 : a1 + 1].mean()
    if a["period"]:
        assert lp.length >= 0.85 * a["period"]
    print(f"\n{m.name}: loop {lp.start}..{lp.end} ({lp.length} frames), period {a['period']}, cost/joint {lp.cost / 20:.3f}")


def _junctions(r):
    return [q for q in r.loop_quality if q is not None] + list(r.transition_quality)


@pytest.mark.parametrize("person", ["p577", "p565"])
def test_kindergator_every_exercise_reaches_every_other(person, graphs, p565):
    """Issue 10's acceptance figures on the shared sessions (docs/method.md "Connected by construction")."""
    r = graphs[1] if person == "p577" else build_graph(p565, preset("default"))
    q, h = r.quality, r.health
    P = r.params
    assert q["reachability"] == 1.0 and not h.dead_ends and not h.unreachable and not h.unusable
    # a tap while a loop plays: the first frame of the motion asked for within 1 s (median), 4 s (worst)
    assert q["latency_median_s"] <= 1.0 and q["latency_worst_s"] <= 4.0
    # every junction as smooth as the capture, bridges included
    after = [x["seam_jerk_after"] for x in _junctions(r)]
    assert all(np.isfinite(after)) and max(after) <= 1.0
    bridges = [t for t in r.transitions if t.synthesized]
    between = [t for t in r.transitions if t.source != t.target]  # skips stay in their motion: not counted
    assert len(bridges) <= 0.1 * len(between)
    for t in r.transitions:
        J = int(np.count_nonzero(r.joint_masks[t.source] & r.joint_masks[t.target]))
        if t.cost / J > P.transitions.max_cost_per_joint:
            assert t.synthesized and t.n > P.splice.n, t
    # the player's own figures agree with the reported ones (one model: playback.py)
    md = r.playback_model()
    assert (md.reach() == h.reach).all()
    kinds = {}
    for t in r.transitions:
        kinds[(t.purpose or "found")] = kinds.get(t.purpose or "found", 0) + 1
    print(f"\n{person}: {len(r.transitions)} transitions ({kinds}), reachability {q['reachability']:.2f}, latency median "
          f"{q['latency_median_s']:.2f} s worst {q['latency_worst_s']:.2f} s (to the loop {q['loop_latency_median_s']:.2f} / "
          f"{q['loop_latency_worst_s']:.2f} s; taps during a one-shot {q['oneshot_latency_median_s']:.2f} / "
          f"{q['oneshot_latency_worst_s']:.2f} s), seam jerk after max {max(after):.2f} (bridges "
          f"{q['seam_jerk']['bridges_after_max'] if q['seam_jerk']['bridges_after_max'] is not None else '-'}), "
          f"{sum(lp is not None for lp in r.loops)} loops")


@pytest.mark.parametrize("person", ["p577", "p565"])
def test_kindergator_skips_shorten_the_waits_of_their_loops(person, graphs, p565):
    """Skips (transitions within one motion, graph-json.md "Skips") are found transitions: under
    the threshold, jumping at least skip_min_gap_s, never bridges; each motion's taps wait less
    with its skips than without them (the playback model's own waits, to every other motion)."""
    r = graphs[1] if person == "p577" else build_graph(p565, preset("default"))
    P = r.params
    skips = [t for t in r.transitions if t.source == t.target]
    assert skips, "the default finds skips on the shared sessions"
    gap = round(P.transitions.skip_min_gap_s * P.fps)
    for t in skips:
        J = int(np.count_nonzero(r.joint_masks[t.source]))
        assert not t.synthesized and t.purpose == "skip" and t.cost / J <= P.transitions.max_cost_per_joint
        assert abs(t.to_frame - t.from_frame) >= gap and r.loops[t.source] is not None
    n_frames = [m.n_frames for m in r.motions]
    with_ = model_of(n_frames, list(r.loops), list(r.transitions), P.splice.n)
    without = model_of(n_frames, list(r.loops), [t for t in r.transitions if t.source != t.target], P.splice.n)
    assert (with_.reach() == without.reach()).all()  # skips shorten waits, they join nothing
    for a in sorted({t.source for t in skips}):
        def mean_wait(md):
            w = [md.tap_waits(a, b)[1] for b in range(len(n_frames)) if b != a]
            return np.mean([np.where(np.isfinite(x), x, 1e4).mean() for x in w])  # a tap that never arrives: very long
        assert mean_wait(with_) < mean_wait(without), r.ids[a]
    print(f"\n{person}: {len(skips)} skips in {len({t.source for t in skips})} motions")


def test_kindergator_skips_over_held_poses_shorten_the_waits(p565):
    """p565 holds its touch-toes and leg-lift poses: skips over holds (transitions.skip_holds, on
    by default) lower the worst and the median switch latency the playback model measures."""
    with_ = build_graph(p565, preset("default")).quality
    without = build_graph(p565, with_overrides(preset("default"), {"transitions.skip_holds": "false"})).quality
    assert with_["latency_worst_s"] < without["latency_worst_s"]
    assert with_["latency_median_s"] < without["latency_median_s"]
    assert with_["reachability"] == without["reachability"] == 1.0
    print(f"\np565 latency median / worst: {without['latency_median_s']:.2f} / {without['latency_worst_s']:.2f} s without "
          f"holds, {with_['latency_median_s']:.2f} / {with_['latency_worst_s']:.2f} s with them")


def test_kindergator_early_exits_shorten_the_waits_and_every_junction_stays_smooth(p565):
    """Early exits (transitions.early_exits, on by default) leave at the first frame of the run into
    a best match: p565's median switch latency goes down, every transition stays under the
    threshold or is a marked bridge, and every junction (skips and early exits included) splices
    with a seam jerk of at most 1.0. A seam limit nothing meets keeps no skip."""
    r = build_graph(p565, preset("default"))
    without = build_graph(p565, with_overrides(preset("default"), {"transitions.early_exits": "false"})).quality
    assert r.quality["latency_median_s"] < without["latency_median_s"]
    assert r.quality["reachability"] == 1.0
    assert r.quality["seam_jerk"]["after_max"] <= 1.0
    thr = r.params.transitions.max_cost_per_joint
    for t in r.transitions:
        J = int(np.count_nonzero(r.joint_masks[t.source] & r.joint_masks[t.target]))
        assert t.synthesized or t.cost / J <= thr + 1e-9
    strict = build_graph(p565, with_overrides(preset("default"), {"bridges.max_seam_jerk": "0.01"}))
    assert not [t for t in strict.transitions if t.source == t.target], "no skip splices that smoothly"
    print(f"\np565 latency median: {without['latency_median_s']:.2f} s without early exits, {r.quality['latency_median_s']:.2f} s with them")


def test_kindergator_transitions_connect_the_exercises(graphs):
    plain, aligned = graphs
    for r in graphs:
        assert r.transitions
        for t in r.transitions:
            a = r.analysis[t.source]["leave"]
            b = r.analysis[t.target]["land"]
            if t.source == t.target:  # a skip lands on toward the exits: no later than the last place to leave
                assert a[0] <= t.from_frame <= a[1] and b[0] <= t.to_frame <= a[1]
            elif not t.synthesized:
                assert a[0] <= t.from_frame <= a[1] and b[0] <= t.to_frame <= b[1]
        assert 0 < r.quality["reachability"] <= 1
        assert r.quality["seam_jerk"]["after_median"] < r.quality["seam_jerk"]["before_median"]
    found = lambda r: [t for t in r.transitions if not t.synthesized]
    assert len(found(aligned)) > len(found(plain))
    for name, r in (("plain", plain), ("aligned", aligned)):
        q = r.quality
        print(f"\n{name}: {len(r.transitions)} transitions ({len(found(r))} found), reachability {q['reachability']:.2f}, seam jerk "
              f"{q['seam_jerk']['before_median']:.2f} -> {q['seam_jerk']['after_median']:.2f}, latency median "
              f"{q['latency_median_s']:.2f} s worst {q['latency_worst_s']:.2f} s; {len(r.health.warnings)} warnings")


def test_forward_lunge_needs_floor_alignment(graphs, p577):
    plain, aligned = graphs
    lunge = 4
    hip_z = [float(np.median(m.joints[:20, 0, 2])) for m in p577]
    assert hip_z[lunge] - np.median(hip_z) > 0.3  # captured about a step further back
    e_plain = [t for t in plain.transitions if lunge in (t.source, t.target) and not t.synthesized]
    e_al = [t for t in aligned.transitions if lunge in (t.source, t.target) and not t.synthesized]
    assert len(e_al) >= 3 * max(1, len(e_plain))
    others = {t.target if t.source == lunge else t.source for t in e_al}
    assert len(others) >= 4
    # the alignment found the step: about 0.45 m along the camera axis
    moves = [abs(t.alignment.translation[2]) for t in e_al if t.alignment is not None]
    assert max(moves) > 0.3
    print(f"\nlunge: {len(e_plain)} transitions without alignment, {len(e_al)} with (to/from {len(others)} motions), "
          f"largest floor shift {max(moves):.2f} m")
