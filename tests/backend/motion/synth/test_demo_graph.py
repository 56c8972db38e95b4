"""The out-of-the-box demo: every motion can be reached from every other one."""

from kinegraph.motion.params import preset
from kinegraph.motion.pipeline import build_graph
from kinegraph.motion.synth.synthetic import demo_motions


def test_demo_graph_connects_every_ordered_pair():
    doc = build_graph(demo_motions(), preset("default")).to_json()
    assert all(m["loop"] is not None for m in doc["motions"])
    assert doc["health"]["reachability"] == 1.0, doc["health"]
    assert not doc["health"].get("dead_ends") and not doc["health"].get("unreachable")
