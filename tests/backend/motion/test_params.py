"""Parameters: presets, one-setting-away fixes, dotted overrides."""

import dataclasses
import json
import math

import pytest

from kinegraph.motion.params import GraphParams, params_from_dict, params_to_dict, preset, with_overrides


def _flat(p, prefix=""):
    out = {}
    for f in dataclasses.fields(p):
        v = getattr(p, f.name)
        if dataclasses.is_dataclass(v):
            out.update(_flat(v, prefix + f.name + "."))
        else:
            out[prefix + f.name] = v
    return out


def test_paper_preset_is_the_literal_method():
    p = preset("paper")
    assert p.loops.weight_exponent == 2.0  # Eq. 3: W = |(p - q) / F|^2
    assert not p.loops.require_local_minimum and p.loops.min_period_fraction == 0 and p.loops.activity_fraction == 0
    assert not p.loops.within_active_part and math.isinf(p.loops.max_length_s)
    assert p.transitions.max_per_pair == 1 and not p.transitions.playable_only
    assert p.splice.n == 2 and not p.align.enabled


def test_default_fixes_are_each_one_setting_from_the_paper():
    paper, default = _flat(preset("paper")), _flat(preset("default"))
    diff = {k: paper[k] for k in paper if k != "name" and paper[k] != default[k]}
    assert {"loops.require_local_minimum", "loops.min_period_fraction", "loops.activity_fraction",
            "transitions.max_per_pair", "transitions.playable_only"} <= set(diff)
    back = with_overrides(preset("default"), {k: str(v) for k, v in diff.items()})
    got = _flat(back)
    assert all(got[k] == paper[k] for k in paper if k != "name")


def test_overrides_parse_by_type_and_do_not_change_the_input():
    base = preset("default")
    p = with_overrides(base, ["loops.min_period_fraction=0.9", "window=7", "align.enabled=false", "loops.max_length_s=inf"])
    assert p.loops.min_period_fraction == 0.9 and p.window == 7 and not p.align.enabled and math.isinf(p.loops.max_length_s)
    assert base.window == 5 and base.align.enabled  # floor alignment is on by default
    assert p.name == "default+custom"
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.window = 3


@pytest.mark.parametrize("bad, words", [
    ({"loops.nope": "1"}, "unknown parameter 'loops.nope'"),
    ({"window": "five"}, "whole number"),
    ({"align.enabled": "maybe"}, "true/false"),
    ({"window": "0"}, "window"),
    ({"loops": "1"}, "is a group"),
    ({"splice.kind": "bezier"}, "cubic"),
    ({"transitions.max_per_pair": 2.5}, "wants an int"),
    ({"loops.weight_exponent": "1e300"}, r"loops.weight_exponent must be in \[0, 10\]"),  # W would underflow to 0
    ({"loops.weight_exponent": "nan"}, "loops.weight_exponent"),
    ({"loops.min_length_s": "100"}, r"loops.min_length_s \(100.0 s\) and loops.max_length_s \(30.0 s\) contradict"),
])
def test_bad_overrides_say_what_is_wrong(bad, words):
    with pytest.raises((ValueError, TypeError), match=words):
        with_overrides(preset("default"), bad)


def test_override_strings_must_be_name_value():
    with pytest.raises(ValueError, match="NAME=VALUE"):
        with_overrides(preset("paper"), ["window"])


def test_unknown_preset():
    with pytest.raises(ValueError, match="choose one of"):
        preset("fast")


def test_params_dict_round_trip_keeps_infinities():
    for name in ("paper", "default"):
        p = preset(name)
        d = params_to_dict(p)
        assert d["loops"]["max_length_s"] in ("inf", 30.0)
        assert params_from_dict(d) == p
        assert params_from_dict(json.loads(json.dumps(d))) == p  # through real JSON ("inf" strings)
    assert params_to_dict(GraphParams())["loops"]["max_length_s"] == "inf"  # an infinite default is written as "inf" too


@pytest.mark.parametrize("override, words", [
    ("transitions.min_separation_s=inf", "transitions.min_separation_s must be a finite number"),  # was OverflowError
    ("transitions.min_separation_s=nan", "transitions.min_separation_s must be a finite number"),
    ("deform.damping=-1", "DeformParams.damping must be a finite number >= 0"),
    ("deform.tolerance=nan", "DeformParams.tolerance must be a finite number >= 0"),
    ("deform.distortion_neighbors=0", "distortion_neighbors must be at least 1"),
    ("repair.temporal_tolerance=inf", "temporal_tolerance must be finite"),
])
def test_absurd_values_are_refused_before_a_build(override, words):
    with pytest.raises(ValueError, match=words):
        with_overrides(preset("default"), [override])


def test_the_playback_search_and_bridges_are_one_setting_from_the_paper():
    d, p = preset("default"), preset("paper")
    assert d.transitions.playable_only and d.transitions.select == "latency" and d.bridges.enabled and d.align.enabled
    assert (d.transitions.leave_after_loop_s, d.transitions.land_before_loop_s) == (4.0, 6.0)
    assert (d.bridges.latency_median_s, d.bridges.latency_worst_s, d.bridges.max_share) == (1.0, 4.0, 0.1)
    assert not p.transitions.playable_only and p.transitions.select == "cost" and not p.bridges.enabled and not p.align.enabled
    for bad in ("transitions.select=fastest", "bridges.blend_s=0", "bridges.max_share=2", "transitions.oneshot_land_share=1.5",
                "transitions.leave_after_loop_s=-1", "bridges.latency_median_s=inf"):
        with pytest.raises(ValueError, match=bad.split("=")[0]):
            with_overrides(d, [bad])
