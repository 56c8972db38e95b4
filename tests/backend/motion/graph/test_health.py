"""Graph health: reachability, dead ends, unreachable motions, bridges, readable warnings — by the
playback model's rules (docs/graph-json.md "Playback"), the same as the latency figures and the player."""

import numpy as np

from kinegraph.motion.graph.health import graph_health
from kinegraph.motion.graph.loops import Loop
from kinegraph.motion.graph.playback import model_of
from kinegraph.motion.graph.transitions import Transition


def _health(ids, frames, loops, ts, n=2):
    return graph_health(ids, model_of(frames, loops, ts, n), loops, ts)


def test_health_of_a_chain():
    ids = ["a", "b", "c"]
    loops = [Loop(9, 49, 0.0), Loop(9, 49, 0.0), None]
    ts = [Transition(0, 1, 20, 20, 0.1), Transition(1, 2, 30, 5, 0.1)]
    h = _health(ids, [60, 60, 60], loops, ts)
    assert h.reach[0, 2] and not h.reach[2, 0] and not h.reach[1, 0]
    assert abs(h.reachability - 3 / 6) < 1e-9
    assert h.dead_ends == [2] and h.unreachable == [0] and h.no_loop == [2] and h.bridges == []
    text = " ".join(h.warnings)
    assert "c is a dead end" in text and "a is unreachable" in text and "c has no loop" in text
    d = h.to_json(ids)
    assert d["reach"]["a"] == ["b", "c"] and d["dead_ends"] == ["c"]


def test_edges_past_a_loop_are_played_to():
    # format /1 called a -> b (leaving at 55, after a's loop 10..49) unusable and b unreachable
    # from a, although its latency figures counted it: the /2 player plays on past the loop
    loops = [Loop(9, 49, 0.0), Loop(9, 49, 0.0)]
    ts = [Transition(0, 1, 55, 20, 0.1), Transition(1, 0, 20, 60, 0.1)]
    model = model_of([80, 80], loops, ts, 2)
    h = graph_health(["a", "b"], model, loops, ts)
    assert h.unusable == [] and h.reach[0, 1] and h.reach[1, 0] and h.reachability == 1.0
    lat = model.latency(30.0)
    assert all(lat[k]["reachable_share"] == 1.0 for k in [(0, 1), (1, 0)])
    # b -> a lands at 61, after a's loop: the player plays on and cuts back to the loop start
    assert any("after a's loop end 49" in w and "cuts back" in w for w in h.warnings)


def test_an_exit_no_way_leads_to_is_unusable():
    # a loops 10..49 and is where the player starts; nothing lands in a before frame 5
    loops = [Loop(9, 49, 0.0), Loop(9, 49, 0.0)]
    ts = [Transition(0, 1, 5, 20, 0.1), Transition(0, 1, 30, 20, 0.1), Transition(1, 0, 20, 20, 0.1)]
    h = _health(["a", "b"], [80, 80], loops, ts)
    assert h.unusable == [0] and h.reachability == 1.0
    assert any("can never be taken" in w for w in h.warnings)


def test_bridges_are_named():
    loops = [Loop(9, 49, 0.0), Loop(9, 49, 0.0)]
    ts = [Transition(0, 1, 30, 20, 0.1), Transition(1, 0, 30, 20, 4.0, n=7, synthesized=True, purpose="join")]
    h = _health(["a", "b"], [80, 80], loops, ts)
    assert h.bridges == [1] and h.reachability == 1.0
    w = [x for x in h.warnings if x.startswith("bridge b -> a")]
    assert len(w) == 1 and "0.200 m per joint" in w[0] and "0.47 s" in w[0]


def test_single_motion_is_fully_reachable():
    h = _health(["a"], [10], [None], [])
    assert h.reachability == 1.0 and h.dead_ends == [] and np.all(h.reach)
