"""Parameters of the graph method's steps: self-loops (``LoopParams``), transitions and skips
(``TransitionParams``), bridges (``BridgeParams``), the skeleton splice (``SpliceParams``) and
floor alignment (``AlignParams``)."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class LoopParams:
    """How a self-loop is chosen inside one motion (Eq. 3 and its fixes)."""

    #: exponent e of the weight W(p, q) = |(p - q) / F|^e multiplied with DistMotion (paper: 2; 0 = no weight)
    weight_exponent: float = 2.0
    #: shortest loop allowed, seconds (paper: a minimal length; 1 s here)
    min_length_s: float = 1.0
    #: longest loop searched, seconds (paper: the whole motion = inf)
    max_length_s: float = math.inf
    #: only local minima of DistMotion over (p, q) are candidates (paper: False, argmin over all pairs)
    require_local_minimum: bool = False
    #: loop at least this fraction of the movement's period estimated from the motion (paper: 0 = off)
    min_period_fraction: float = 0.0
    #: loop's mean joint movement per frame at least this fraction of the active part's (paper: 0 = off)
    activity_fraction: float = 0.0
    #: both ends of the loop inside the motion's active part, not its idle head or tail (paper: False)
    within_active_part: bool = False
    #: no loop when DistMotion per joint exceeds this, metres (paper: no limit = inf; the default
    #: preset uses the transition threshold, 0.08, which is ours, not the paper's: see TransitionParams)
    max_cost_per_joint: float = math.inf
    #: largest share of untracked frames inside a loop (paper: 1 = no limit)
    max_untracked_share: float = 1.0
    #: longest period searched when estimating the movement's period, seconds
    max_period_s: float = 10.0
    #: of the few best candidates, take the first whose junction's seam jerk after splicing is at
    #: most this (1.0 = as smooth as the motion's own movement); the best when none is (paper: inf)
    max_seam_jerk: float = math.inf
    #: a motion whose body moves over the floor at least this fast during its active part (mean speed
    #: of the hips, m/s) travels: its loop windows are compared after floor alignment and the loop
    #: carries that transform (paper: inf = never, frames are compared in place)
    travel_min_speed: float = math.inf


@dataclass(frozen=True)
class TransitionParams:
    """How transition edges between two motions are chosen (section 4.4 and its fixes)."""

    #: no transition when DistMotion per joint exceeds this, metres. The paper uses a threshold but
    #: gives no value; 0.08 is the product's, chosen on real Kinect v1 sessions (DESIGN.md section 4)
    #: and measured on the shared ones: the same movement phase matches at 0.02-0.05, noise of a
    #: person standing still stays under 0.035, whole-body pose changes are 0.18 and more, one arm
    #: raised sideways is about 0.08 (docs/method.md "The 0.08 m per joint threshold")
    max_cost_per_joint: float = 0.08
    #: most transitions per ordered pair of motions (paper: 1)
    max_per_pair: int = 1
    #: several transitions of a pair must be separated local minima (paper: False, one global minimum)
    require_local_minimum: bool = False
    #: least distance in source frames between two transitions of the same pair, seconds
    min_separation_s: float = 0.5
    #: only frames the playback model can play (docs/graph-json.md "Playback"): leave from the source
    #: loop onward, land where playing forward leads into the target loop (paper: False, all frames)
    playable_only: bool = False
    #: with playable_only: how far past a loop's end a transition may leave, seconds (0: inside the loop)
    leave_after_loop_s: float = 0.0
    #: with playable_only: how far before a loop's start a transition may land, seconds (0: inside the loop)
    land_before_loop_s: float = 0.0
    #: with playable_only, into a motion without a loop: land while at least 1 - this share of its
    #: movement (cumulative joint speed) is still ahead (1: anywhere)
    oneshot_land_share: float = 1.0
    #: with playable_only, out of a motion without a loop: leave once this share of its movement has
    #: been shown (0: anywhere)
    oneshot_leave_share: float = 0.0
    #: how a pair's transitions are chosen among its candidates: "cost" (the cheapest separated local
    #: minima; paper: the single cheapest) or "latency" (greedily those that most shorten the wait of a
    #: tap at a random moment of the source's playing for the target, ties by cost)
    select: str = "cost"
    #: skips: transitions from a motion's loop to a later (or earlier) frame of the same motion
    #: where the pose matches under ``max_cost_per_joint`` (Kovar et al. 2002 take frame pairs within
    #: one motion as well), chosen greedily by how much each shortens the waits of the loop's tap
    #: moments for the other motions; at most this many per motion (paper: 0, none)
    skips_per_motion: int = 0
    #: a skip jumps at least this far, seconds (shorter jumps save less than their blend shows)
    skip_min_gap_s: float = 0.5
    #: skips may also jump over a held pose: from a frame p to the far end of the unbroken run of
    #: frames after it whose DistMotion to p stays under ``max_cost_per_joint`` (a hold has no local
    #: minimum away from the diagonal; docs/method.md "Skips"; paper: False)
    skip_holds: bool = False
    #: also offer, for each best-matching pair, the earliest source frame of the unbroken run into it
    #: still under ``max_cost_per_joint`` (the first moment a settling body is close enough), for
    #: ``select="latency"`` to choose (docs/method.md "Early exits"; paper: False)
    early_exits: bool = False


@dataclass(frozen=True)
class BridgeParams:
    """Bridges: synthesized transitions that keep the graph strongly connected (not in the paper)."""

    #: join motions that cannot reach one another by the cheapest transitions above the threshold (paper: False)
    enabled: bool = False
    #: blend of a bridge's splice, seconds: 2n frames with n = floor(blend_s * fps / 2), at least splice.n
    blend_s: float = 0.5
    #: no bridge dearer than this DistMotion per joint, metres (inf: always join)
    max_cost_per_joint: float = math.inf
    #: shortcuts: while the median switch latency over ordered pairs (sources with a loop) exceeds
    #: this, add bridges out of loops that shorten it most, seconds (0: bridges only to connect)
    latency_median_s: float = 0.0
    #: ... or while the worst switch latency exceeds this, seconds (0: no limit)
    latency_worst_s: float = 0.0
    #: no shortcut dearer than this DistMotion per joint, metres
    shortcut_max_cost_per_joint: float = 0.16
    #: bridges (shortcuts and joins) at most this share of all transitions; joins are always made
    max_share: float = 0.1
    #: a join takes the cheapest candidate whose splice is at most this seam jerk (1.0 = as smooth as
    #: the capture), the smoothest when none is; a shortcut must be (inf: cheapest regardless)
    max_seam_jerk: float = 1.0


@dataclass(frozen=True)
class SpliceParams:
    """The skeleton splice at a junction (paper 4.3)."""

    #: frames replaced on each side of a junction (paper: 2)
    n: int = 2
    #: spline through the n + 1 frames beyond the replaced ones on each side: "cubic" (paper) or "linear"
    kind: str = "cubic"


@dataclass(frozen=True)
class AlignParams:
    """Floor alignment of a transition's target (Kovar, Gleicher, Pighin 2002)."""

    #: align the target on the floor (translation in x, z and rotation about y) before comparing (paper: False)
    enabled: bool = False
    #: vertical axis of the capture space (Kinect camera space: y up)
    up_axis: int = 1
