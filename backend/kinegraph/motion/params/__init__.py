"""Parameters of the motion-graph build, as frozen dataclasses.

Every rule of the method is a named field. ``preset("paper")`` is the paper taken literally
(DESIGN.md section 4); ``preset("default")`` fixes what the literal method gets wrong, and every
fix is one setting away from the paper's value. ``with_overrides`` applies dotted
``NAME=VALUE`` strings (``"loops.min_period_fraction=0.9"``) with type checking.

One module a part: the groups of the graph method (``method``: loops, transitions, bridges,
splice, align), of the clouds (``clouds``: repair, deform), the whole build's ``GraphParams``
with its range checks (``build``), the two presets (``presets``) and the dotted overrides and
their dict form (``overrides``). The names below are the package's public face; a leaf, it
imports nothing else of the core.
"""

from __future__ import annotations

from kinegraph.motion.params.build import GraphParams
from kinegraph.motion.params.clouds import DeformParams, RepairParams
from kinegraph.motion.params.method import AlignParams, BridgeParams, LoopParams, SpliceParams, TransitionParams
from kinegraph.motion.params.overrides import params_from_dict, params_to_dict, with_overrides
from kinegraph.motion.params.presets import PRESETS, preset

__all__ = [
    "DeformParams",
    "RepairParams",
    "LoopParams",
    "TransitionParams",
    "SpliceParams",
    "AlignParams",
    "BridgeParams",
    "GraphParams",
    "preset",
    "PRESETS",
    "with_overrides",
    "params_to_dict",
    "params_from_dict",
]
