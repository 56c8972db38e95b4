"""The two presets: ``"paper"``, the paper taken literally, and ``"default"``, which fixes what the
literal method gets wrong, every fix one setting away from the paper's value."""

from __future__ import annotations

from kinegraph.motion.params.build import GraphParams
from kinegraph.motion.params.clouds import DeformParams, RepairParams
from kinegraph.motion.params.method import AlignParams, BridgeParams, LoopParams, SpliceParams, TransitionParams


def _paper() -> GraphParams:
    return GraphParams(
        name="paper",
        # Embedded Deformation as Sumner, Schmid and Pauly (2007) define it and the paper uses it:
        # Euclidean neighbours (k = 4, weights 1/10/100 as in DeformParams), minimised to convergence
        # (until a step moves no point by more than 1 um). Gauss-Newton alone needs up to ~4,200
        # iterations on real spliced frames; Newton steps once within 1 cm reach the same minimum
        # (to 0.002 mm) in far fewer. The cap is never what stops it (docs/clouds.md, "Two variants")
        deform=DeformParams(skeleton_aware=False, iterations=10000, tolerance=0.0, step_tolerance=1e-6,
                            newton_below=0.01),
    )


def _default() -> GraphParams:
    return GraphParams(
        name="default",
        loops=LoopParams(
            weight_exponent=2.0,
            min_length_s=1.0,
            max_length_s=30.0,
            require_local_minimum=True,
            min_period_fraction=0.85,
            activity_fraction=0.5,
            within_active_part=True,
            max_cost_per_joint=0.08,
            max_untracked_share=0.05,
            # walking, even slowly, is 0.4 m/s and more; a body that stays in place has no mean floor
            # speed beyond a shift of its hips that stays (at most 1.5 d / T for a shift d during an
            # active part of T seconds: 0.3 m over 2 s gives 0.22 m/s)
            travel_min_speed=0.3,
            max_seam_jerk=1.0,
        ),
        transitions=TransitionParams(
            max_cost_per_joint=0.08,
            max_per_pair=4,
            require_local_minimum=True,
            min_separation_s=0.5,
            playable_only=True,
            leave_after_loop_s=4.0,
            land_before_loop_s=6.0,  # the lead-in of 9 in 10 takes: docs/method.md
            oneshot_land_share=0.5,
            oneshot_leave_share=0.9,
            select="latency",
            # an exit late in a take (after more repetitions than the loop holds) or a long loop with
            # one exit: a skip ahead to a matching pose nearer the exits (docs/method.md "Skips")
            skips_per_motion=4,
            skip_min_gap_s=0.5,
            skip_holds=True,
            early_exits=True,
        ),
        bridges=BridgeParams(enabled=True, blend_s=0.5, latency_median_s=1.0, latency_worst_s=4.0),
        splice=SpliceParams(n=2, kind="cubic"),
        align=AlignParams(enabled=True),
        # nearest bone segment and a threshold relative to the motion's median fit: the paper's
        # 0.1 m to the nearest joint flags every frame of real MSR Action3D depth (docs/clouds.md)
        # and short glitches are bridged by interpolating the good neighbours (exemplars of other
        # moments are ~3 cm off even when they fit; interpolation ~1.3 cm on paper-4)
        repair=RepairParams(distance="bone", threshold_mode="relative", relative_factor=1.1, min_improvement=0.05,
                            temporal_gap=6, temporal_tolerance=0.3),
    )


#: preset name -> factory
PRESETS = {"paper": _paper, "default": _default}


def preset(name: str) -> GraphParams:
    """The parameters of a named preset: ``"paper"`` (literal method) or ``"default"``."""
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; choose one of {sorted(PRESETS)}")
    return PRESETS[name]()
