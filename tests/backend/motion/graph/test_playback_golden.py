"""The golden playback cases (tests/golden/playback_cases.json) hold what kinegraph.motion.graph.playback
answers on their stored graphs; the JavaScript player is checked against the same file
(tests/web/viewer/golden.test.mjs).

When a test here fails after a deliberate change of the playback rules (playback.py and
player.js together) or of the pipeline's graphs, regenerate the file:
``.venv/bin/python tests/golden/make_playback_cases.py`` (see its docstring).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from golden.make_playback_cases import (OUT, case_of, cases_of, dumps, playback_graph, real_graph, stored_graphs)
from kgtest import dataset_path
from kinegraph.motion.graph.playback import model_from_graph_json

REGENERATE = "playback.py's answers on the stored graphs changed: regenerate with .venv/bin/python tests/golden/make_playback_cases.py"


@pytest.fixture(scope="module")
def stored():
    return json.loads(OUT.read_text())


def _close(a, b, path=""):
    """Equal, floats to 1e-9 (the world matrices: numpy's 4x4 products may round differently)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and list(a) == list(b), path
        for k in a:
            _close(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), f"{path}: {len(a)} vs {len(b)} items"
        for i, (x, y) in enumerate(zip(a, b)):
            _close(x, y, f"{path}[{i}]")
    elif isinstance(a, float) or isinstance(b, float):
        assert math.isclose(a, b, rel_tol=0, abs_tol=1e-9), f"{path}: {a} vs {b}"
    else:
        assert a == b, f"{path}: {a!r} vs {b!r}"


def test_the_file_holds_the_real_builds_and_the_hand_made_graph(stored):
    assert [c["name"] for c in stored["cases"]] == ["hand-made", "kindergator-p577", "kindergator-p565"]
    for c in stored["cases"]:
        assert len(c["graph"]["motions"]) >= 6 and len(c["plans"]) > 300 and len(c["scripts"]) >= 5
        steps = sum(s["steps"] for s in c["scripts"])
        assert sum(len(s["shown"]) for s in c["scripts"]) == 4 * steps
    real = [c for c in stored["cases"] if c["name"] != "hand-made"]
    assert all(any(s["events"] for s in c["scripts"]) for c in real)


@pytest.mark.parametrize("index", [0, 1, 2])
def test_python_answers_equal_the_stored_answers(stored, index):
    c = stored["cases"][index]
    try:
        _close(case_of(c["name"], c["source"], c["graph"]), c, c["name"])
    except AssertionError as err:
        raise AssertionError(f"{err}\n{REGENERATE}") from None


def test_the_stored_graphs_are_what_the_generator_makes_of_them(stored):
    """The playback graph of a stored graph is itself (the manifest shape round-trips through
    model_from_graph_json), and its ranges are the model's."""
    for c in stored["cases"]:
        assert playback_graph(c["graph"]) == c["graph"]
        md = model_from_graph_json(c["graph"])
        assert [m["range"] for m in c["graph"]["motions"]] == [[lo, hi] for lo, hi in zip(md.lo, md.hi)]


def test_the_generator_output_is_deterministic(stored):
    graphs = stored_graphs(stored)
    once, twice = dumps(cases_of(graphs)), dumps(cases_of(graphs))
    assert once == twice
    _close(json.loads(once), stored)


@pytest.mark.slow
def test_building_a_real_graph_twice_gives_the_same_playback_graph():
    dataset_path("kinect_v1", "kindergator")
    a, b = real_graph("p577"), real_graph("p577")
    assert a == b
    assert np.all([m["frames"] > 0 for m in a["motions"]]) and a["transitions"]
