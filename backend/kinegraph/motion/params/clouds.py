"""Parameters of the cloud steps: exemplar repair of skeletons (``RepairParams``, ``clouds.fitting``)
and Embedded Deformation of spliced frames' clouds (``DeformParams``, ``clouds.deform``)."""

from __future__ import annotations

import math
from dataclasses import dataclass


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
