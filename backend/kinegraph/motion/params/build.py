"""All parameters of one motion-graph build (``GraphParams``) and their range checks (``check_params``).

Window half-width N
-------------------
The default N = 5 frames gives a 10-frame window (0.33 s at 30 fps). Real Kinect v1 joints
jitter by 1-3 cm from frame to frame; averaging DistPose over 10 frames brings that noise down to
the level where a matched pair reflects the pose and its direction of movement (a pendulum half a
period apart differs over the window even where single poses agree), while a window much longer
than a third of a second would blur the short exercises of Kinder-Gator (one arm raise is about
1.5 s) and push candidate frames away from the ends of short takes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from kinegraph.motion.params.clouds import DeformParams, RepairParams
from kinegraph.motion.params.method import AlignParams, BridgeParams, LoopParams, SpliceParams, TransitionParams


@dataclass(frozen=True)
class GraphParams:
    """All parameters of one motion-graph build."""

    #: preset these values came from ("paper", "default" or "custom" once overridden)
    name: str = "paper"
    #: frame rate the motions are resampled to before the build, frames per second
    fps: float = 30.0
    #: window half-width N of DistMotion (Eq. 2), frames; see the module docstring for the choice
    window: int = 5
    loops: LoopParams = field(default_factory=LoopParams)
    transitions: TransitionParams = field(default_factory=TransitionParams)
    bridges: BridgeParams = field(default_factory=BridgeParams)
    splice: SpliceParams = field(default_factory=SpliceParams)
    align: AlignParams = field(default_factory=AlignParams)
    #: cloud/skeleton fit error and exemplar repair (paper 4.4; fitting.RepairParams)
    repair: RepairParams = field(default_factory=RepairParams)
    #: Embedded Deformation of spliced frames' clouds (deform.DeformParams)
    deform: DeformParams = field(default_factory=DeformParams)

    def __post_init__(self) -> None:
        check_params(self)


def check_params(p: GraphParams) -> None:
    """Raise ``ValueError`` naming the field when a value is out of range."""
    def bad(name: str, why: str) -> None:
        raise ValueError(f"parameter {name} {why}")

    if not (0 < p.fps <= 1000):
        bad("fps", f"must be in (0, 1000], got {p.fps}")
    if not (1 <= p.window <= 60):
        bad("window", f"must be 1..60 frames, got {p.window}")
    lp = p.loops
    if not (0 <= lp.weight_exponent <= 10):  # NaN fails too; far above 10, W underflows to 0 and ties every loop
        bad("loops.weight_exponent", f"must be in [0, 10] (paper: 2), got {lp.weight_exponent}")
    if not lp.min_length_s > 0:
        bad("loops.min_length_s", f"must be > 0 seconds, got {lp.min_length_s}")
    if not lp.max_length_s > lp.min_length_s:
        raise ValueError(f"parameters loops.min_length_s ({lp.min_length_s} s) and loops.max_length_s ({lp.max_length_s} s) "
                         "contradict: the shortest loop allowed must be shorter than the longest; change one of them")
    if not (0 <= lp.min_period_fraction <= 10):
        bad("loops.min_period_fraction", f"must be in [0, 10], got {lp.min_period_fraction}")
    if not (0 <= lp.activity_fraction <= 1):
        bad("loops.activity_fraction", f"must be in [0, 1], got {lp.activity_fraction}")
    if not lp.max_cost_per_joint > 0:
        bad("loops.max_cost_per_joint", f"must be > 0 metres, got {lp.max_cost_per_joint}")
    if not (0 <= lp.max_untracked_share <= 1):
        bad("loops.max_untracked_share", f"must be in [0, 1], got {lp.max_untracked_share}")
    if not (0 < lp.max_period_s <= 120):
        bad("loops.max_period_s", f"must be in (0, 120] seconds, got {lp.max_period_s}")
    if not lp.max_seam_jerk > 0:
        bad("loops.max_seam_jerk", f"must be > 0 (inf = no check), got {lp.max_seam_jerk}")
    if not lp.travel_min_speed > 0:  # NaN fails too; inf = never align a loop (the paper)
        bad("loops.travel_min_speed", f"must be > 0 metres per second (inf = never), got {lp.travel_min_speed}")
    tp = p.transitions
    if not tp.max_cost_per_joint > 0:
        bad("transitions.max_cost_per_joint", f"must be > 0 metres, got {tp.max_cost_per_joint}")
    if not (1 <= tp.max_per_pair <= 100):
        bad("transitions.max_per_pair", f"must be 1..100, got {tp.max_per_pair}")
    if not (0 <= tp.min_separation_s < math.inf):  # NaN and inf fail too (frame counts are whole numbers)
        bad("transitions.min_separation_s", f"must be a finite number >= 0 seconds, got {tp.min_separation_s}")
    if tp.select not in ("cost", "latency"):
        bad("transitions.select", f"must be 'cost' or 'latency', got {tp.select!r}")
    if not (0 <= tp.skips_per_motion <= 100):
        bad("transitions.skips_per_motion", f"must be 0..100, got {tp.skips_per_motion}")
    if not (0 < tp.skip_min_gap_s < math.inf):
        bad("transitions.skip_min_gap_s", f"must be a finite number > 0 seconds, got {tp.skip_min_gap_s}")
    for name in ("leave_after_loop_s", "land_before_loop_s"):
        v = getattr(tp, name)
        if not (0 <= v < math.inf):
            bad(f"transitions.{name}", f"must be a finite number >= 0 seconds, got {v}")
    for name in ("oneshot_land_share", "oneshot_leave_share"):
        v = getattr(tp, name)
        if not (0 <= v <= 1):
            bad(f"transitions.{name}", f"must be in [0, 1], got {v}")
    bp = p.bridges
    if not (0 < bp.blend_s <= 5):
        bad("bridges.blend_s", f"must be in (0, 5] seconds, got {bp.blend_s}")
    if not bp.max_cost_per_joint > 0:
        bad("bridges.max_cost_per_joint", f"must be > 0 metres, got {bp.max_cost_per_joint}")
    for name in ("latency_median_s", "latency_worst_s"):
        v = getattr(bp, name)
        if not (0 <= v < math.inf):
            bad(f"bridges.{name}", f"must be a finite number >= 0 seconds (0 = off), got {v}")
    if not bp.shortcut_max_cost_per_joint > 0:
        bad("bridges.shortcut_max_cost_per_joint", f"must be > 0 metres, got {bp.shortcut_max_cost_per_joint}")
    if not (0 <= bp.max_share <= 1):
        bad("bridges.max_share", f"must be in [0, 1], got {bp.max_share}")
    if not bp.max_seam_jerk > 0:
        bad("bridges.max_seam_jerk", f"must be > 0 (inf: no limit), got {bp.max_seam_jerk}")
    sp = p.splice
    if not (0 <= sp.n <= 30):
        bad("splice.n", f"must be 0..30 frames (0 = no splicing), got {sp.n}")
    if sp.kind not in ("cubic", "linear"):
        bad("splice.kind", f"must be 'cubic' or 'linear', got {sp.kind!r}")
    if p.align.up_axis not in (0, 1, 2):
        bad("align.up_axis", f"must be 0, 1 or 2, got {p.align.up_axis}")
