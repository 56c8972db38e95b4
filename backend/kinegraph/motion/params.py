"""Parameters of the motion-graph build, as frozen dataclasses.

Every rule of the method is a named field. ``preset("paper")`` is the paper taken literally
(DESIGN.md section 4); ``preset("default")`` fixes what the literal method gets wrong, and every
fix is one setting away from the paper's value. ``with_overrides`` applies dotted
``NAME=VALUE`` strings (``"loops.min_period_fraction=0.9"``) with type checking.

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

import dataclasses
import math
import typing
from dataclasses import dataclass, field
from typing import Any, Mapping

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


#: choices of RepairParams
DISTANCES = ("joint", "bone")
ALIGNS = ("raw", "root")
MODES = ("absolute", "relative")


@dataclass(frozen=True)
class DeformParams:
    """Knobs of Embedded Deformation.

    Sumner, Schmid and Pauly's (2007) values, which the defaults keep: ``point_neighbors`` = 4
    (each point follows its k = 4 nearest nodes, d_max the distance to the 5th) and the weights
    ``w_rot``, ``w_reg``, ``w_con`` = 1, 10, 100.  Sumner et al. also use Euclidean neighbours
    (``skeleton_aware=False``) and minimise with Gauss-Newton to convergence.  The rest is ours:
    ``n_nodes``, ``node_neighbors``, ``damping``, ``bone_samples`` (Sumner et al.'s handles are
    picked by the user), ``sample_points``, the distortion measure and the stopping rules.  The
    product's defaults depart from Sumner in two places: ``skeleton_aware=True`` and
    ``iterations=3`` (at most three Gauss-Newton iterations, so a frame whose handles move far
    stops short of the minimum).  The ``paper`` preset (``params.preset("paper")``) runs plain
    Sumner to convergence: ``skeleton_aware=False, iterations=10000, tolerance=0,
    step_tolerance=1e-6, newton_below=0.01``.  See docs/clouds.md "Two variants".

    Attributes
    ----------
    enabled : bool
        Deform the clouds of spliced frames at all (``deform_splices``; off: spliced frames show
        the captured clouds they replace).
    n_nodes : int
        Deformation-graph nodes, farthest-point samples of the cloud.
    node_neighbors : int
        Nearest nodes each node is tied to by E_reg.
    point_neighbors : int
        Nearest nodes each point and handle follows (Sumner: k = 4).
    w_rot, w_reg, w_con : float
        Energy weights (Sumner: 1, 10, 100).
    iterations : int
        Most Gauss-Newton iterations (linear solves, a rejected and re-damped step included).
    tolerance : float
        Stop when an iteration lowers the energy by less than this fraction (0 = only when it
        does not lower it at all).
    step_tolerance : float
        Stop when an undamped step moves no point and no handle by more than this (metres; an
        upper bound, ``DeformReport.last_step``); 0 = off.  A step that would raise the energy
        while moving nothing by more than this is rounding noise at the minimum, and stops too.
    newton_below : float
        Once a Gauss-Newton step moves no point by more than this (metres), add the second-order
        terms of E_rot that Gauss-Newton drops: exact Newton steps, damped and checked like the
        Gauss-Newton ones, to the same minimum.  Gauss-Newton converges only linearly where
        E_rot stays large at the minimum (handles that ask for stretch: the maps cannot all be
        rotations), on real frames sometimes over thousands of iterations; Newton finishes in
        a few.  0 = Gauss-Newton throughout.
    damping : float
        Tiny Levenberg damping of the normal equations, so parts of the graph no handle
        reaches stay where they are instead of making the system singular.
    bone_samples : int
        Handles placed along each bone between its joints (``skeleton_handles``).
    sample_points : int
        At most this many points (even stride) are used to sample the nodes; 0 = all.
    distortion_points : int
        Points (even stride) whose k-NN edges measure the edge-length distortion; 0 = skip.
    distortion_neighbors : int
        k of those k-NN edges.
    skeleton_aware : bool
        When the source skeleton is given, label every point, node and handle with its nearest
        bone and let a point follow, and a node be tied to, only nodes on the same or an
        adjacent bone (sharing a joint).  Plain Euclidean neighbours (Sumner et al.) glue an arm
        hanging beside the torso, or two legs, together so that one drags the other.
    """

    enabled: bool = True  # deform the clouds of spliced frames (paper: yes)
    n_nodes: int = 100  # deformation-graph nodes (~100-300)
    node_neighbors: int = 6  # E_reg neighbours per node
    point_neighbors: int = 4  # nodes blended per point (Sumner: 4)
    w_rot: float = 1.0  # rotation-likeness weight (Sumner: 1)
    w_reg: float = 10.0  # neighbour-consistency weight (Sumner: 10)
    w_con: float = 100.0  # handle weight (Sumner: 100)
    iterations: int = 3  # most Gauss-Newton iterations (product: 3; Sumner: until converged, see docs/clouds.md)
    tolerance: float = 1e-3  # stop at this relative energy decrease
    step_tolerance: float = 0.0  # stop when a step moves no point more than this, metres (0 = off)
    newton_below: float = 0.0  # exact Newton steps once a step moves no point more than this, metres (0 = never)
    damping: float = 1e-6  # Levenberg damping (keeps unreached parts still)
    bone_samples: int = 3  # handles per bone besides its joints
    sample_points: int = 5000  # points used for node sampling, 0 = all
    distortion_points: int = 1000  # points measuring edge-length distortion, 0 = skip
    distortion_neighbors: int = 6  # k-NN edges per measured point
    skeleton_aware: bool = True  # blend/tie only nodes on the same or adjacent bones (Sumner: False)

    def __post_init__(self) -> None:
        if self.n_nodes < 2:
            raise ValueError(f"DeformParams.n_nodes must be at least 2, got {self.n_nodes}")
        if self.node_neighbors < 1 or self.point_neighbors < 1:
            raise ValueError("DeformParams.node_neighbors and point_neighbors must be at least 1")
        for name in ("w_rot", "w_reg", "w_con"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"DeformParams.{name} must be a finite weight >= 0, got {v}")
        if self.w_con <= 0:
            raise ValueError("DeformParams.w_con must be > 0, or the handles pull nothing")
        if self.iterations < 1:
            raise ValueError(f"DeformParams.iterations must be at least 1, got {self.iterations}")
        if self.bone_samples < 0 or self.sample_points < 0 or self.distortion_points < 0:
            raise ValueError("DeformParams.bone_samples, sample_points and distortion_points must be >= 0")
        if self.distortion_neighbors < 1:
            raise ValueError(f"DeformParams.distortion_neighbors must be at least 1, got {self.distortion_neighbors}")
        for name in ("tolerance", "damping", "step_tolerance", "newton_below"):  # NaN or a negative value would make Gauss-Newton meaningless
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"DeformParams.{name} must be a finite number >= 0, got {v}")


@dataclass(frozen=True)
class RepairParams:
    """Knobs of the cloud/skeleton repair; defaults are the paper's method.

    Attributes
    ----------
    enabled : bool
        Run repair and exclusion at all (fit errors are still measured when off).
    threshold : float
        Fit error in metres above which a frame is suspect, and above which it is excluded after
        repair (paper: 0.1 m), when ``threshold_mode="absolute"``.
    threshold_mode : {"absolute", "relative"}
        "absolute" (paper): ``threshold`` metres for every motion.  "relative": ``relative_factor``
        times the motion's median fit error, because the fit error of a correct skeleton depends
        on body size, sensor and cloud coverage (about 0.11-0.15 m with nearest joints on the
        synthetic actor and on real MSR Action3D depth, so 0.1 m flags every frame there).
    relative_factor : float
        Multiple of the median fit error above which a frame is suspect ("relative").
    relative_window : int
        Frames of the running median the "relative" threshold follows (0: the whole motion's
        median).  The fit error of a correct skeleton changes with the pose (raised arms put more
        surface far from the bones); a wrong skeleton is an outlier against its neighbours.
    min_improvement : float
        An exemplar replaces a skeleton only when it lowers the fit error by at least this
        fraction (paper: 0, any improvement).  Stops a correct skeleton whose pose fits a little
        worse being swapped for another frame's pose that fits a little better.
    temporal_gap : int
        Also offer, for a run of at most this many suspect frames between two good frames, the
        linear interpolation of the good frames' skeletons as a candidate (0: off, the paper).
        An exemplar is another moment's pose, a few centimetres off even when it fits; the
        interpolation keeps the motion continuous across short glitches.
    temporal_tolerance : float
        The interpolation is taken unless the best exemplar fits better by more than this
        fraction.
    distance : {"joint", "bone"}
        Point-to-skeleton distance: nearest joint (paper) or nearest bone segment.
    exemplar_align : {"raw", "root"}
        Use exemplar skeletons where they were captured (paper) or translated so their root joint
        lies on the suspect frame's root joint.
    fit_points : int
        Points per frame (even stride) used for fit errors; 0 = every point (exact).
    coarse_points : int
        Random points per suspect frame used to rank all exemplars (coarse stage).
    fine_candidates : int
        Best exemplars of the coarse stage re-scored on ``fit_points`` points (fine stage).
    pool_max : int
        Most exemplar skeletons searched: above it, an even stride through all valid frames of
        all motions (0: every valid frame). Bounds the search of a long session.
    root_joint : int
        Index of the root joint used by ``exemplar_align="root"`` (Kinect v1 HipCenter = 0).
    seed : int
        Seed of the coarse stage's random point subsets (results are reproducible).
    """

    enabled: bool = True  # run repair + exclusion (paper: yes)
    threshold: float = 0.1  # m; suspect / exclusion fit error (paper: 0.1 m)
    threshold_mode: str = "absolute"  # "absolute" (paper) or "relative" to the motion's median
    relative_factor: float = 1.15  # suspect above this multiple of the median fit ("relative")
    relative_window: int = 0  # frames of the running median for "relative" (0 = whole motion)
    min_improvement: float = 0.0  # least relative fit gain for a replacement (paper: 0)
    temporal_gap: int = 0  # longest run of suspect frames bridged by interpolation (paper: 0 = off)
    temporal_tolerance: float = 0.02  # interpolation wins unless an exemplar fits this much better
    distance: str = "joint"  # "joint" (paper) or "bone" segments
    exemplar_align: str = "raw"  # "raw" (paper) or "root"-translated exemplars
    fit_points: int = 4096  # points per frame for fit errors, 0 = all (exact)
    coarse_points: int = 64  # random points ranking every exemplar
    fine_candidates: int = 8  # exemplars re-scored with fit_points points
    pool_max: int = 8_000  # most exemplars searched (an even stride above it); 0 = all valid frames
    root_joint: int = 0  # root for "root" alignment (Kinect v1 HipCenter)
    seed: int = 0  # seed of the coarse subsets

    def __post_init__(self) -> None:
        if self.distance not in DISTANCES:
            raise ValueError(f"RepairParams.distance must be one of {DISTANCES}, got {self.distance!r}")
        if self.threshold_mode not in MODES:
            raise ValueError(f"RepairParams.threshold_mode must be one of {MODES}, got {self.threshold_mode!r}")
        if not (math.isfinite(self.relative_factor) and self.relative_factor > 1.0):
            raise ValueError(f"RepairParams.relative_factor must be a number > 1, got {self.relative_factor}")
        if self.relative_window < 0:
            raise ValueError(f"RepairParams.relative_window must be >= 0 frames (0 = whole motion), got {self.relative_window}")
        if self.temporal_gap < 0 or not (math.isfinite(self.temporal_tolerance) and self.temporal_tolerance >= 0):
            raise ValueError(f"RepairParams.temporal_gap and temporal_tolerance must be finite and >= 0, "
                             f"got {self.temporal_gap} and {self.temporal_tolerance}")
        if not 0.0 <= self.min_improvement < 1.0:
            raise ValueError(f"RepairParams.min_improvement must be in [0, 1), got {self.min_improvement}")
        if self.exemplar_align not in ALIGNS:
            raise ValueError(f"RepairParams.exemplar_align must be one of {ALIGNS}, got {self.exemplar_align!r}")
        if not (math.isfinite(self.threshold) and self.threshold > 0):
            raise ValueError(f"RepairParams.threshold must be a positive distance in metres, got {self.threshold}")
        if self.fit_points < 0:
            raise ValueError(f"RepairParams.fit_points must be >= 0 (0 = all points), got {self.fit_points}")
        if self.coarse_points < 1 or self.fine_candidates < 1:
            raise ValueError("RepairParams.coarse_points and fine_candidates must be at least 1")
        if self.pool_max < 0:
            raise ValueError(f"RepairParams.pool_max must be >= 0 exemplars (0 = all valid frames), got {self.pool_max}")
        if self.root_joint < 0:
            raise ValueError(f"RepairParams.root_joint must be a joint index >= 0, got {self.root_joint}")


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


# ---------------------------------------------------------------------------- overrides

def _field_names(obj: Any, prefix: str = "") -> list[str]:
    out = []
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if dataclasses.is_dataclass(v):
            out += _field_names(v, prefix + f.name + ".")
        else:
            out.append(prefix + f.name)
    return out


def _parse_value(name: str, text: Any, typ: Any) -> Any:
    if not isinstance(text, str):
        value = text
    elif typ is bool:
        low = text.strip().lower()
        if low in ("1", "true", "yes", "on"):
            return True
        if low in ("0", "false", "no", "off"):
            return False
        raise ValueError(f"parameter {name} wants true/false, got {text!r}")
    elif typ is int:
        try:
            return int(text)
        except ValueError:
            raise ValueError(f"parameter {name} wants a whole number, got {text!r}") from None
    elif typ is float:
        try:
            return float(text)
        except ValueError:
            raise ValueError(f"parameter {name} wants a number (inf allowed), got {text!r}") from None
    else:
        return text
    # non-string values (from JSON or Python): check the type
    if typ is bool and not isinstance(value, bool):
        raise TypeError(f"parameter {name} wants a bool, got {type(value).__name__}")
    if typ is int and (isinstance(value, bool) or not isinstance(value, int)):
        raise TypeError(f"parameter {name} wants an int, got {type(value).__name__}")
    if typ is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise TypeError(f"parameter {name} wants a number, got {type(value).__name__}")
        return float(value)
    if typ is str and not isinstance(value, str):
        raise TypeError(f"parameter {name} wants a string, got {type(value).__name__}")
    return value


def _set(obj: Any, path: list[str], raw: Any, full: str) -> Any:
    hints = typing.get_type_hints(type(obj))
    names = {f.name for f in dataclasses.fields(obj)}
    head = path[0]
    if head not in names:
        raise KeyError(head)
    cur = getattr(obj, head)
    if len(path) == 1:
        if dataclasses.is_dataclass(cur):
            raise ValueError(f"parameter {full} is a group; set one of its fields, e.g. {full}.{dataclasses.fields(cur)[0].name}")
        return dataclasses.replace(obj, **{head: _parse_value(full, raw, hints[head])})
    if not dataclasses.is_dataclass(cur):
        raise KeyError(full)
    return dataclasses.replace(obj, **{head: _set(cur, path[1:], raw, full)})


def with_overrides(params: GraphParams, overrides: Mapping[str, Any] | list[str]) -> GraphParams:
    """A copy of ``params`` with dotted names set, e.g. ``{"loops.min_period_fraction": "0.9"}``.

    Parameters
    ----------
    params : GraphParams
        Starting values (not changed).
    overrides : mapping of str to str or value, or list of "NAME=VALUE" strings
        String values are parsed by the field's type (bool: true/false, float: "inf" allowed).

    Raises
    ------
    ValueError
        For an unknown name (the message lists the known ones), a value that does not parse, or a
        value out of range.
    """
    if isinstance(overrides, (list, tuple)):
        pairs = {}
        for item in overrides:
            if not isinstance(item, str) or "=" not in item:
                raise ValueError(f"parameter override {item!r} must look like NAME=VALUE, e.g. window=5")
            k, v = item.split("=", 1)
            pairs[k.strip()] = v.strip()
        overrides = pairs
    out = params
    for name, raw in overrides.items():
        if name == "name":
            raise ValueError("parameter 'name' is the preset's name; choose a preset instead of setting it")
        try:
            out = _set(out, name.split("."), raw, name)
        except KeyError:
            known = ", ".join(n for n in _field_names(params) if n != "name")
            raise ValueError(f"unknown parameter {name!r}; known parameters: {known}") from None
    if overrides:
        out = dataclasses.replace(out, name=params.name if params.name.endswith("+custom") else params.name + "+custom")
    return out


def params_to_dict(params: GraphParams) -> dict[str, Any]:
    """Nested plain dict (JSON-ready: infinities become the string "inf")."""
    def conv(v: Any) -> Any:
        if isinstance(v, float) and math.isinf(v):
            return "inf" if v > 0 else "-inf"
        if isinstance(v, dict):
            return {k: conv(x) for k, x in v.items()}
        return v
    return conv(dataclasses.asdict(params))


def params_from_dict(d: Mapping[str, Any]) -> GraphParams:
    """Inverse of ``params_to_dict``; unknown names raise ``ValueError``."""
    flat: dict[str, Any] = {}

    def walk(prefix: str, m: Mapping[str, Any]) -> None:
        for k, v in m.items():
            if isinstance(v, Mapping):
                walk(prefix + k + ".", v)
            else:
                flat[prefix + k] = v

    walk("", d)
    name = flat.pop("name", "custom")
    # strings such as "inf" go through the string parser; other values are type checked
    base = dataclasses.replace(GraphParams(), name=name)
    out = base
    for k, v in flat.items():
        if isinstance(v, str) and v in ("inf", "-inf"):
            v = float(v)
        try:
            out = _set(out, k.split("."), v, k)
        except KeyError:
            raise ValueError(f"unknown parameter {k!r} in stored params") from None
    return out
