"""The /2 playback model (kinegraph.motion.graph.playback; docs/graph-json.md "Playback (format /2)").

Small hand-made graphs: the Player, stepped frame by frame, does what PlaybackModel promised, and
the two disagreements of format /1 that issue 10 names stay fixed:

(a) "latency counted routes a looping player never takes (it lands before a loop's start and waits
    for an exit after the loop's end)": the player now takes such a route, arriving exactly when
    ``PlaybackModel.plan`` said;
(b) "health called pairs unreachable that the player and the latency figures reach":
    ``PlaybackModel.reach()`` agrees with finite latency for every pair and with a Player arriving.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from kinegraph.motion.graph.playback import Edge, PlaybackModel, model_from_graph_json
from kinegraph.motion.graph.player import Player

E = Edge


def _turn(angle, tx, tz):
    c, s = math.cos(angle), math.sin(angle)
    return ((c, 0.0, s, tx), (0.0, 1.0, 0.0, 0.0), (-s, 0.0, c, tz), (0.0, 0.0, 0.0, 1.0))


def late_exit_graph() -> PlaybackModel:
    """A loops; A -> B lands at B 5, before B's loop 30..59; B's only exit leaves at 75, after the
    loop's end, into C's loop; C -> A closes the circle."""
    loops = [E(0, 49, 0, 10, 2), E(1, 59, 1, 30, 2), E(2, 69, 2, 20, 2)]
    trans = [E(0, 30, 1, 5, 2), E(1, 76, 2, 40, 2), E(2, 50, 0, 20, 2)]
    return PlaybackModel([60, 90, 80], loops, trans)


def at_tap(md: PlaybackModel, a: int, tap: tuple[int, int]) -> Player:
    """A player at tap moment (frame, r) of motion a's idle playing (inside its loop's splice
    for r > 0)."""
    f, r = tap
    p = Player(md)
    lp = md.loops[a]
    if r == 0:
        p.reset(a, f)
    else:  # inside the loop edge at spliced frame k = span - r: walk there from just before its entry
        p.reset(a, lp.entry - 1)
        for _ in range(lp.span - r + 1):
            p.step()
        assert p.edge == -(a + 2) and p.k == lp.span - r
    return p


def stands_for(md: PlaybackModel, p: Player) -> int:
    """The captured frame of p.motion that the shown frame stands for (-1: a frame of the source)."""
    if p.frame >= 0:
        return p.frame
    e = md.trans[p.edge] if p.edge >= 0 else md.loops[-p.edge - 2]
    return e.q1 + p.k - e.n if p.k >= e.n else -1


def play_request(md: PlaybackModel, p: Player, b: int, limit: int = 5000) -> dict:
    """Request b and step: the steps at which the first transition's first frame, b's first frame
    and b's loop are shown, the fulfilment ('arrive' event) and the first rule-4 cut."""
    plan = p.request(b)
    first_edge = plan["transition"] if plan else None
    got = {"first": None, "frame": None, "loop": None, "arrive": None, "cut": None, "plan": plan}
    lp = md.loops[b]
    for s in range(1, limit + 1):
        before = p.shown()
        p.step()
        if got["cut"] is None and p.edge == before[2] == -1 and p.motion == before[0] and p.frame != before[1] + 1:
            got["cut"] = s  # rule 4
        if got["first"] is None and p.edge == first_edge and p.k == 0:
            got["first"] = s
        f = stands_for(md, p)
        if p.motion == b and f >= 0:
            if got["frame"] is None:
                got["frame"] = s
            if got["loop"] is None and (lp is None or lp.q1 <= f <= lp.p):
                got["loop"] = s
        if p.events and got["arrive"] is None:
            got["arrive"] = p.events[-1][2]
        if got["loop"] is not None and got["arrive"] is not None:
            break
    return got


# ---------------------------------------------------------------------------- (a)
def test_a_player_takes_a_route_that_lands_before_a_loop_and_leaves_after_it():
    md = late_exit_graph()
    assert [md.lo, md.hi] == [[10, 5, 20], [49, 74, 69]]  # B is shown from its landing to its late exit
    checked = 0
    for tap in md.taps(0):
        plan = md.plan(2, 0, *tap)
        assert plan is not None and plan["route"] == [0, 1]  # A -> B -> C
        p = at_tap(md, 0, tap)
        got = play_request(md, p, 2)
        assert got["plan"] == plan
        assert (got["first"], got["frame"], got["loop"]) == (plan["first_wait"], plan["frame_wait"], plan["wait"]), tap
        checked += 1
    assert checked == md.loops[0].p - md.loops[0].q1 + 1
    # in B the player played on past its loop (never took it) from the landing to the exit
    p = at_tap(md, 0, md.taps(0)[0])
    p.request(2)
    shown = []
    while p.motion != 2:
        p.step()
        shown.append(p.shown())
    in_b = [s for s in shown if s[0] == 1 and s[2] == -1]
    assert [s[1] for s in in_b] == list(range(md.trans[0].land + 1, md.trans[1].entry))
    assert not any(s[2] == -3 for s in shown)  # B's loop edge


def test_a_the_latency_figures_count_what_the_player_takes():
    md = late_exit_graph()
    lat = md.latency(30.0)
    total, frame, first = md.tap_waits(0, 2)
    assert np.isfinite(total).all() and (first == 0).all()
    assert lat[(0, 2)]["loop_worst_s"] == pytest.approx(total.max() / 30.0)
    assert lat[(0, 2)]["via"] == [1]
    # every tap moment's wait is what playing takes
    for tap, w, fw in zip(md.taps(0), total, frame):
        got = play_request(md, at_tap(md, 0, tap), 2)
        assert (got["loop"], got["frame"]) == (w, fw)


# ---------------------------------------------------------------------------- (b)
def health_graphs() -> list[PlaybackModel]:
    """Graphs where format /1's health (loop frames only) and its player disagreed with latency."""
    gs = [late_exit_graph()]
    # D is only entered before its loop and left after it; E is a loopless motion entered after its
    # exit and before it (the landing after its exit cuts back to lo, then leaves)
    loops = [E(0, 40, 0, 10, 2), E(1, 50, 1, 30, 1), None, E(3, 60, 3, 20, 0)]
    trans = [E(0, 20, 1, 5, 2), E(1, 70, 2, 50, 2), E(2, 30, 3, 25, 1), E(0, 35, 2, 10, 2),
             E(3, 40, 0, 30, 0), E(1, 60, 3, 45, 2)]
    gs.append(PlaybackModel([50, 80, 70, 70], loops, trans))
    # a dead end and a motion that can only be left by a transition no way into it can wait for
    loops = [E(0, 30, 0, 5, 2), None, E(2, 40, 2, 10, 2)]
    trans = [E(0, 20, 1, 10, 2), E(0, 25, 2, 15, 2), E(2, 12, 0, 12, 2)]
    gs.append(PlaybackModel([40, 40, 50], loops, trans))
    return gs


@pytest.mark.parametrize("g", range(3))
def test_b_reach_agrees_with_latency_and_with_a_player(g):
    md = health_graphs()[g]
    R = md.reach()
    lat = md.latency(30.0)
    bound = 4 * sum(md.F)
    cuts = 0
    for a in range(md.M):
        for b in range(md.M):
            if a == b:
                continue
            total, _, _ = md.tap_waits(a, b)
            assert R[a, b] == bool(np.isfinite(total).any()) == (lat[(a, b)]["reachable_share"] > 0), (a, b)
            arrived = False
            for tap, w in zip(md.taps(a), total):
                got = play_request(md, at_tap(md, a, tap), b, limit=bound)
                arrived |= got["arrive"] is not None
                # every finite wait is what playing takes (a moment past every exit of a motion
                # without a loop waits through the rule-4 cut to lo, and its wait counts it);
                # a moment the figures call "never" never arrives
                assert (got["arrive"] is not None) == math.isfinite(w), (a, b, tap)
                if math.isfinite(w):
                    assert got["loop"] == w, (a, b, tap)
                    cuts += got["cut"] is not None
            assert arrived == R[a, b], (a, b)
    if g == 1:
        assert cuts > 0  # motion 2 is entered after its exit: the cut is counted, not "never"
    if g == 2:
        assert R.sum(axis=1)[1] == 1  # the dead end reaches nothing
        assert R[0, 1] and not R[1, 0]


def test_b_the_real_graphs_reach_what_they_report():
    """The golden real builds: reach equals finite latency, pair by pair."""
    import json

    from kgtest import REPO

    doc = json.loads((REPO / "tests" / "golden" / "playback_cases.json").read_text())
    for c in doc["cases"]:
        md = model_from_graph_json(c["graph"])
        R = md.reach()
        for a in range(md.M):
            for b in range(md.M):
                if a != b:
                    assert R[a, b] == bool(np.isfinite(md.tap_waits(a, b)[0]).any()), (c["name"], a, b)


# ---------------------------------------------------------------------------- rules
def test_edge_entry_land_span():
    assert (E(0, 40, 1, 10, 2).entry, E(0, 40, 1, 10, 2).land, E(0, 40, 1, 10, 2).span) == (39, 11, 3)
    assert (E(0, 40, 1, 10, 0).entry, E(0, 40, 1, 10, 0).land, E(0, 40, 1, 10, 0).span) == (41, 10, 0)
    assert (E(0, 40, 1, 10, 1).entry, E(0, 40, 1, 10, 1).land, E(0, 40, 1, 10, 1).span) == (40, 10, 1)


def test_wait_forward_round_the_loop_by_the_cut_or_never():
    md = late_exit_graph()  # B: loop 30..59 (n 2: entry 58, land 31), L = 30
    assert md.wait(1, 10, 40) == 30  # forward
    assert md.wait(1, 10, 70) == 60  # forward past the loop
    assert md.wait(1, 45, 40) == 40 - 45 + 30  # once round
    assert md.wait(1, 57, 32) == 32 - 57 + 30  # f + 1 = entry(loop): the loop is next
    assert md.wait(1, 57, 31) == math.inf  # before the loop's land: not after one pass
    # past the loop's entry: on to hi, the rule-4 cut to the loop start (30), then forward
    assert md.wait(1, 60, 40) == md.hi[1] - 60 + 1 + 40 - 30
    assert md.wait(1, 60, 31) == md.hi[1] - 60 + 1 + 1 and md.wait(1, 60, 30) == math.inf
    assert md.wait(1, 10, 9) == math.inf  # before the loop: the loop comes first, then 9 is behind
    f = np.arange(0, 90)
    for x in (5, 31, 32, 40, 58, 70):
        assert np.array_equal(md.waits(1, f, x), [md.wait(1, int(v), x) for v in f])


def test_goal_before_inside_and_after_the_target_loop():
    loops = [E(0, 40, 0, 10, 2), E(1, 50, 1, 20, 2)]
    trans = [E(0, 30, 1, 5, 2), E(0, 31, 1, 25, 2), E(0, 32, 1, 55, 2), E(1, 30, 0, 15, 0)]
    md = PlaybackModel([60, 70], loops, trans)
    assert md.hi[1] == 56  # land of the landing after the loop
    assert [md.goal(k) for k in range(4)] == [2 + 15, 2, 2 + (56 - 55 + 1), 0]
    for k in range(3):  # the player reaches B's loop exactly goal(k) steps after the first frame
        p = Player(md)
        p.reset(0, md.trans[k].entry - 1)
        p.planned, p.target = k, 1  # as a plan would have it
        got = play_request(md, p, 1) if False else None
        p.step()
        assert p.edge == k and p.k == 0
        steps = 0
        while not (p.motion == 1 and 20 <= stands_for(md, p) <= 50):
            p.step()
            steps += 1
        assert steps == md.goal(k)


def test_ranges():
    md = late_exit_graph()
    assert md.lo == [10, 5, 20] and md.hi == [49, 74, 69]
    # without edges: the whole motion; the start frame counts
    md = PlaybackModel([30, 20], [None, None], [], start=(1, 7))
    assert (md.lo, md.hi) == ([0, 7], [29, 7])


def test_taps_are_one_loop_pass():
    md = late_exit_graph()
    lp = md.loops[0]
    tp = md.taps(0)
    assert len(tp) == lp.p - lp.q1 + 1
    assert tp[:2] == [(12, 0), (13, 0)] and tp[-4:] == [(11, 3), (11, 2), (11, 1), (11, 0)]
    # idle playing visits exactly these moments, in this order, once per pass
    p = Player(md)
    p.reset(0, lp.land)
    seen = []
    for _ in range(len(tp)):
        p.step()
        seen.append((p.standing[1], 0) if p.standing else (lp.land, lp.span - p.k))
    assert seen == tp


def test_a_loop_alignment_moves_the_world_at_each_pass_from_the_nth_spliced_frame():
    M = _turn(0.2, 0.5, 0.0)
    md = PlaybackModel([40], [E(0, 30, 0, 10, 2, M)], [])
    p = Player(md)
    worlds = []
    for _ in range(2 * 21):
        p.step()
        worlds.append((p.edge, p.k, p.world.copy()))
    first = next(i for i, (e, k, _) in enumerate(worlds) if e == -2 and k == 2)
    assert np.allclose(worlds[first - 1][2], np.eye(4)) and np.allclose(worlds[first][2], np.asarray(M))
    assert np.allclose(worlds[-1][2], np.asarray(M) @ np.asarray(M))


def test_rule_4_cut_then_home_from_a_landing_after_the_only_exit():
    """A loopless motion entered after its only exit: plays to hi, cuts to lo, then heads home
    (before the fix it cycled lo..hi for ever although latency and health had it leave)."""
    loops = [E(0, 60, 0, 20, 2), None]
    trans = [E(0, 30, 1, 20, 2), E(0, 40, 1, 80, 2), E(1, 51, 0, 30, 2)]
    md = PlaybackModel([100, 100], loops, trans)
    assert (md.lo[1], md.hi[1]) == (20, 81)
    p = Player(md)
    p.reset(0, 31)
    assert p.request(1)["transition"] == 1
    cut = home = None
    for s in range(1, 400):
        p.step()
        if p.motion == 1 and p.frame == 20 and cut is None:
            cut = s
        if cut is not None and p.motion == 0 and p.edge == -1:
            home = s
            break
    assert cut == 7 + 4 + 1  # 32..38, t1's 4 spliced frames (standing at 81 = hi), then the cut to 20
    # from lo the way home (t2, entry 50) is planned at the cut: 20 -> 49, then t2's frames
    assert home == cut + (50 - 20) + 2 * 2
    assert p.events == [("arrive", 1, p.events[0][2])]  # the way home raises no event
    assert md.reach()[1, 0]


def test_requests_cancel_and_events():
    md = late_exit_graph()
    p = Player(md)
    assert p.request(0) == {"transition": -1, "wait": 0.0, "first_wait": 0.0, "frame_wait": 0.0, "route": []}
    plan = p.request(1)
    assert p.target == 1 and p.planned == plan["transition"]
    while p.edge != plan["transition"]:
        p.step()
    assert p.heading == 1
    p.request(1)  # the motion the transition leads to: cancels
    assert p.target == -1
    for _ in range(10):
        p.step()
    assert p.motion == 1 and p.events == []


def test_ties_go_to_the_lowest_index():
    loops = [E(0, 40, 0, 10, 2), E(1, 40, 1, 10, 2)]
    trans = [E(0, 20, 1, 15, 2), E(0, 30, 1, 15, 2), E(0, 20, 1, 15, 2)]
    md = PlaybackModel([50, 50], loops, trans)
    assert md.plan(1, 0, 12)["transition"] == 0
    assert md.plan(1, 0, 25)["transition"] == 1
    assert md.plan(1, 0, 31)["transition"] == 0  # round the loop


def test_an_unavailable_transition_is_skipped_and_planned_once_available():
    md = late_exit_graph()
    ok = {"on": False}
    p = Player(md, available=lambda u: u != 0 or ok["on"])
    assert p.request(1) is None and p.target == 1
    for _ in range(100):
        p.step()
    assert p.motion == 0 and p.planned == -1
    ok["on"] = True
    for _ in range(200):
        p.step()
        if p.events:
            break
    assert p.events and p.events[0][:2] == ("arrive", 1)


def test_model_from_graph_json_reads_per_edge_n_start_and_loop_alignment():
    doc = {"format": "kinegraph.graph/2", "fps": 30, "start": {"motion": "b", "frame": 12},
           "motions": [{"id": "a", "frames": 50, "loop": {"start": 10, "end": 40, "n": 0, "alignment": {"matrix": [list(r) for r in _turn(0.1, 0, 0)]}}},
                       {"id": "b", "frames": 50, "loop": None}],
           "transitions": [{"from": "a", "to": "b", "from_frame": 20, "to_frame": 12, "n": 3, "alignment": None}],
           "splices": {"n": 2, "items": []}}
    md = model_from_graph_json(doc)
    assert md.start == (1, 12) and md.loops[0].n == 0 and md.trans[0].n == 3
    assert np.allclose(md.loops[0].matrix, _turn(0.1, 0, 0))
    # /1: the splices' n, no start (the first looped motion's loop start)
    doc1 = {"format": "kinegraph.graph/1", "fps": 30,
            "motions": [{"id": "a", "frames": 50, "loop": {"start": 10, "end": 40, "splice": 0}}, {"id": "b", "frames": 50, "loop": None}],
            "transitions": [{"from": "a", "to": "b", "from_frame": 20, "to_frame": 12, "splice": 1}],
            "splices": {"n": 2, "items": [{}, {}]}}
    md1 = model_from_graph_json(doc1)
    assert md1.start == (0, 10) and md1.loops[0].n == 2 and md1.trans[0].n == 2


def test_routes_go_by_the_first_frame_of_the_motion_asked_for():
    """A's two exits into B: one leaves early and lands in B's lead-in, 40 frames before B's loop;
    one leaves 20 frames later and lands inside the loop. Routes go by B's first frame (what a
    visitor sees switch), so the early one is planned although B's loop comes later by it; the
    time until the loop is the one along that route, and a Player shows both when planned."""
    loops = [E(0, 79, 0, 10, 2), E(1, 99, 1, 50, 2)]
    trans = [E(0, 30, 1, 10, 2), E(0, 50, 1, 60, 2), E(1, 90, 0, 20, 2)]
    md = PlaybackModel([90, 110], loops, trans)
    f = 20  # standing in A's loop, before both exits
    plan = md.plan(1, 0, f)
    assert plan["transition"] == 0 and plan["route"] == [0]
    t0, t1 = md.trans[0], md.trans[1]
    assert plan["first_wait"] == t0.entry - f and plan["frame_wait"] == t0.entry - f + t0.n
    assert plan["wait"] == t0.entry - f + md.goal(0) == plan["frame_wait"] + (loops[1].q1 - t0.q1)
    # by the loop the late exit would have won: the old rule's choice, now not taken
    assert t1.entry - f + md.goal(1) < plan["wait"]
    got = play_request(md, at_tap(md, 0, (f, 0)), 1)
    assert (got["first"], got["frame"], got["loop"]) == (plan["first_wait"], plan["frame_wait"], plan["wait"])
    loop_w, frame_w, first = md.tap_waits(0, 1)
    k = [i for i, tp in enumerate(md.taps(0)) if tp == (f, 0)][0]
    assert (first[k], frame_w[k], loop_w[k]) == (0, plan["frame_wait"], plan["wait"])


def test_a_skip_within_a_motion_is_planned_taken_and_left_out_of_arrivals():
    """A's only exit into B leaves at 140, long after A's loop 10..79; a skip of A (40 -> 130)
    jumps toward it. A tap at 20 is answered through the skip, the Player takes it, plans on
    where it lands and arrives when the plan said; the skip is no way into A (its routes and the
    latency's "via" leave it out), and a 'skip' to the next frame is refused."""
    loops = [E(0, 79, 0, 10, 2), E(1, 59, 1, 30, 2)]
    exit_, back, skip = E(0, 140, 1, 35, 2), E(1, 50, 0, 20, 2), E(0, 40, 0, 130, 2)
    without = PlaybackModel([150, 90], loops, [exit_, back])
    md = PlaybackModel([150, 90], loops, [exit_, back, skip])
    f = 20
    slow, fast = without.plan(1, 0, f), md.plan(1, 0, f)
    assert slow["route"] == [0] and slow["frame_wait"] == exit_.entry - f + exit_.n
    assert fast["route"] == [2, 0] and fast["transition"] == 2
    assert fast["frame_wait"] == (skip.entry - f) + skip.span + (exit_.entry - skip.land) + exit_.n < slow["frame_wait"]
    got = play_request(md, at_tap(md, 0, (f, 0)), 1)
    # the request is fulfilled when the exit's spliced frames are done (n - 1 after B's first frame)
    assert (got["first"], got["frame"], got["arrive"]) == (fast["first_wait"], fast["frame_wait"], fast["frame_wait"] + exit_.n - 1)
    # arriving in A is only from B: the skip starts no route into A, and "via" names no motion
    assert md.arrive[0] == [1] and md.is_skip(2) and not md.is_skip(0)
    assert md.latency(30.0)[(0, 1)]["via"] == []
    assert md.reach().all()
    with pytest.raises(ValueError, match="a skip must jump"):
        PlaybackModel([150, 90], loops, [exit_, back, E(0, 40, 0, 41, 2)])
