"""Frame checks of hand edits shared by apply_edits and the API (no motions needed)."""

from __future__ import annotations

import pytest

from kinegraph.motion.graph.edit_checks import check_edits

FRAMES = {"m1": 100, "m2": 80}


@pytest.mark.parametrize("loops, transitions, match", [
    ({"m1": {"start": 0, "end": 50}}, None, "1 <= start"),
    ({"m1": {"start": 40, "end": 42}}, None, "too short for its splice"),
    ({"m1": (60, 50)}, None, "start < end"),
    ({"m3": (10, 50)}, None, "unknown motion id"),
    ({"m1": {"start": 10}}, None, "keys"),
    (None, [{"from": "m1", "to": "m1", "from_frame": 50, "to_frame": 51}], "which plays anyway"),
    (None, [{"from": "m1", "to": "m2", "from_frame": 50, "to_frame": 0}], "to_frame in 1..79"),
    (None, [{"from": "m1", "to": "m2", "from_frame": 50}], "lacks"),
    (None, [{"from": "m1", "to": "zz", "from_frame": 50, "to_frame": 3}], "unknown motion id"),
    (None, ["m1->m2"], "must be an object"),
])
def test_edits_the_core_cannot_apply_are_refused_with_the_reason(loops, transitions, match):
    with pytest.raises(ValueError, match=match):
        check_edits(FRAMES, 2, loops=loops, transitions=transitions)


def test_fractional_frames_are_a_type_error_and_good_edits_pass():
    with pytest.raises(TypeError, match="whole frame number"):
        check_edits(FRAMES, 2, loops={"m1": {"start": 10.5, "end": 50}})
    check_edits(FRAMES, 2, loops={"m1": {"start": 10, "end": 50}, "m2": None},
                transitions=[{"from": "m1", "to": "m2", "from_frame": 50, "to_frame": 3},
                             {"from": "m1", "to": "m1", "from_frame": 50, "to_frame": 80}])  # a skip within m1
