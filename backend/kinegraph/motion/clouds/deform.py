"""Embedded Deformation of a point cloud by skeleton handles (DESIGN.md section 4.7).

Sumner, Schmid and Pauly, "Embedded Deformation for Shape Manipulation" (SIGGRAPH 2007):

* a **deformation graph** of N nodes g_j sampled on the cloud (farthest-point sampling), each
  carrying an affine map (R_j 3x3, t_j): a position v near node j moves to
  R_j (v - g_j) + g_j + t_j;
* every point (and every handle) follows its k nearest nodes with weights
  w_j(v) = (1 - ||v - g_j|| / d_max)^2, normalised, d_max the distance to the (k+1)-th nearest
  node;
* energies, all in metres except E_rot:
  E_rot = sum_j  (c1.c2)^2 + (c1.c3)^2 + (c2.c3)^2 + (c1.c1-1)^2 + (c2.c2-1)^2 + (c3.c3-1)^2
  (c1..c3 the columns of R_j: how far each map is from a rotation);
  E_reg = sum_j sum_{k in N(j)} || R_j (g_k - g_j) + g_j + t_j - (g_k + t_k) ||^2
  (neighbouring maps agree);
  E_con = sum_l || v~(h_l) - q_l ||^2  (each handle h_l, deformed through the same node blending,
  reaches its target q_l);
* E = w_rot E_rot + w_reg E_reg + w_con E_con, minimised by Gauss-Newton with Levenberg damping
  (``deform_gn``, compiled) on sparse normal equations (an L D L^T factorisation in node
  blocks, ``deform_ldl.SPDSolver``).  E_reg and E_con are linear in the unknowns, so their
  part of J^T J is assembled once a cloud; only the 9x9 blocks of E_rot change per iteration.

For a spliced frame the handles are the captured skeleton's joints and points sampled along its
bones; their targets are the same places on the spliced skeleton (``skeleton_handles``).
Coordinates are metres, so the paper's weights apply to metre-sized residuals.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from kinegraph.motion.clouds.deform_graph import apply_maps, blend, bone_labels, node_reach, sample_nodes
from kinegraph.motion.clouds.deform_gn import STOPS, gauss_newton, rot_hessians, rot_terms
from kinegraph.motion.clouds.deform_ldl import SPDSolver
from kinegraph.motion.joints import KINECT_V1_BONES
from kinegraph.motion.params import DeformParams

__all__ = ["DeformFrame", "DeformParams", "DeformReport", "embedded_deform", "skeleton_handles", "edge_distortion"]


@dataclass(frozen=True)
class DeformReport:
    """How a deformation went.

    Attributes
    ----------
    n_nodes : int
        Nodes of the deformation graph.
    iterations : int
        Gauss-Newton iterations run (linear solves, rejected steps included).
    e_rot, e_reg, e_con : float
        Final energies (unweighted).
    handle_shift_mean : float
        Mean distance (m) from handles to their targets: how far the cloud was asked to move.
    handle_residual_mean, handle_residual_max : float
        Mean and largest distance (m) from the deformed handles to their targets.
    edge_distortion_mean, edge_distortion_p95 : float
        Relative change |l' - l| / l of the points' k-NN edge lengths (mean, 95th percentile);
        NaN when not measured.
    stop : str
        Why Gauss-Newton stopped: ``"energy"`` (relative decrease below ``tolerance``),
        ``"step"`` (a step below ``step_tolerance``) or ``"iterations"`` (the cap).
    last_step : float
        Bound (m) on how far the last accepted step moved any point or handle:
        max over nodes of |dt_j| + ||dR_j||_F r_j, r_j the farthest point or handle node j moves
        (a point's move is a convex blend of its nodes' moves).  A large value at
        ``stop="iterations"`` says the result was still moving when the cap stopped it; a
        small one does not prove it converged (Gauss-Newton can creep).  0 when no step was
        accepted.
    """

    n_nodes: int
    iterations: int
    e_rot: float
    e_reg: float
    e_con: float
    handle_shift_mean: float
    handle_residual_mean: float
    handle_residual_max: float
    edge_distortion_mean: float
    edge_distortion_p95: float
    stop: str = "iterations"
    last_step: float = 0.0

    @property
    def converged(self) -> bool:
        """Stopped by a tolerance, not by the iteration cap."""
        return self.stop != "iterations"

    def to_json(self) -> dict:
        return {k: (float(v) if isinstance(v, float) else v) for k, v in self.__dict__.items()}


# ---------------------------------------------------------------------------------- energies
def _linear_jacobian(g, edges, hidx, hw, h, params):
    """Sparse Jacobian J (rows, 12N) of the linear residuals r = J x + c, and E_reg's rows of c
    (the handles' rows of c depend on the targets: ``_linear_constant``)."""
    N = len(g)
    sreg = np.sqrt(params.w_reg)
    scon = np.sqrt(params.w_con)
    rows, cols, vals = [], [], []
    # E_reg: e = R_j d + g_j + t_j - g_k - t_k, d = g_k - g_j; 3 rows per edge
    j, k = edges[:, 0], edges[:, 1]
    E = len(edges)
    d = g[k] - g[j]
    r_idx = np.arange(E)[:, None] * 3 + np.arange(3)[None, :]  # (E, 3)
    for c in range(3):  # d e_r / d R_j[r, c] = d_c
        rows.append(r_idx.ravel())
        cols.append((12 * j[:, None] + 3 * c + np.arange(3)[None, :]).ravel())
        vals.append((sreg * np.repeat(d[:, c : c + 1], 3, axis=1)).ravel())
    rows += [r_idx.ravel(), r_idx.ravel()]
    cols += [(12 * j[:, None] + 9 + np.arange(3)).ravel(), (12 * k[:, None] + 9 + np.arange(3)).ravel()]
    vals += [np.full(3 * E, sreg), np.full(3 * E, -sreg)]
    c_reg = sreg * (g[j] - g[k]).ravel()
    # E_con: v = sum_m w_m [R_i (h - g_i) + g_i + t_i] - q; 3 rows per handle
    H = len(h)
    base = 3 * E
    hr = base + np.arange(H)[:, None] * 3 + np.arange(3)[None, :]  # (H, 3)
    for m in range(hidx.shape[1]):
        i = hidx[:, m]
        wm = hw[:, m]
        loc = h - g[i]
        for c in range(3):
            rows.append(hr.ravel())
            cols.append((12 * i[:, None] + 3 * c + np.arange(3)[None, :]).ravel())
            vals.append((scon * wm[:, None] * np.repeat(loc[:, c : c + 1], 3, axis=1)).ravel())
        rows.append(hr.ravel())
        cols.append((12 * i[:, None] + 9 + np.arange(3)).ravel())
        vals.append(np.repeat(scon * wm, 3))
    J = sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(3 * E + 3 * H, 12 * N)
    )
    return J, c_reg, 3 * E


def _linear_constant(g, hidx, hw, q, c_reg, params):
    """c of r = J x + c for handle targets q (H, 3): E_reg's rows, then the handles'."""
    c_con = -q.copy()
    for m in range(hidx.shape[1]):
        c_con += hw[:, m][:, None] * g[hidx[:, m]]
    return np.concatenate([c_reg, np.sqrt(params.w_con) * c_con.ravel()])


_ROT_HESS = rot_hessians()


def _unpack(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """x (N, 12) -> R (N, 3, 3) with x[j, 3c + r] = R_j[r, c], and t (N, 3)."""
    R = x[:, :9].reshape(-1, 3, 3).transpose(0, 2, 1)
    return R, x[:, 9:12]


# ---------------------------------------------------------------------------------- public
def skeleton_handles(
    joints_src: np.ndarray,
    joints_dst: np.ndarray,
    *,
    bones: np.ndarray | None = None,
    per_bone: int = 3,
    mask: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Handles of a skeleton-driven deformation: joints and points along bones, and their targets.

    Parameters
    ----------
    joints_src, joints_dst : ndarray of shape (J, 3)
        Skeleton the cloud was captured with, and the skeleton it must follow.
    bones : ndarray of shape (B, 2), int, optional
        Bones as (parent, child) pairs (default: Kinect v1 bones).
    per_bone : int
        Handles per bone strictly between its joints, evenly spaced.
    mask : ndarray of shape (J,), bool, optional
        Joints to use (default: all); bones need both ends.

    Returns
    -------
    handles_src, handles_dst : ndarray of shape (H, 3), float64
        The same material places on the two skeletons.
    """
    a = np.asarray(joints_src, dtype=np.float64)
    b = np.asarray(joints_dst, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 3 or a.shape != b.shape:
        raise ValueError(f"joints_src and joints_dst must both have shape (J, 3), got {a.shape} and {b.shape}")
    J = len(a)
    bones = np.asarray(KINECT_V1_BONES if bones is None else bones, dtype=np.int64).reshape(-1, 2)
    if bones.size and bones.max() >= J:
        raise ValueError(f"bones refer to joint {bones.max()} but the skeleton has {J} joints; pass bones=")
    mask = np.ones(J, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    src, dst = [a[mask]], [b[mask]]
    if per_bone > 0 and len(bones):
        ok = mask[bones[:, 0]] & mask[bones[:, 1]]
        bo = bones[ok]
        s = (np.arange(1, per_bone + 1) / (per_bone + 1))[None, :, None]
        src.append((a[bo[:, 0], None] + s * (a[bo[:, 1], None] - a[bo[:, 0], None])).reshape(-1, 3))
        dst.append((b[bo[:, 0], None] + s * (b[bo[:, 1], None] - b[bo[:, 0], None])).reshape(-1, 3))
    return np.concatenate(src), np.concatenate(dst)


def edge_distortion(before: np.ndarray, after: np.ndarray, *, n_points: int = 2000, k: int = 6) -> np.ndarray:
    """Relative change of k-NN edge lengths of a point set moved from ``before`` to ``after``.

    Parameters
    ----------
    before, after : ndarray of shape (P, 3)
        The same points before and after a deformation.
    n_points : int
        At most this many points (even stride) are measured; 0 = all.
    k : int
        Nearest neighbours (in ``before``) per measured point.

    Returns
    -------
    ndarray of shape (E,), float64
        |l' - l| / l for every measured edge.
    """
    before = np.asarray(before)
    after = np.asarray(after)
    if before.shape != after.shape or before.ndim != 2 or before.shape[1] != 3:
        raise ValueError(f"before and after must have the same shape (P, 3), got {before.shape} and {after.shape}")
    return _edge_change(after, *_edge_neighbours(before, n_points, k))


def _edge_neighbours(before: np.ndarray, n_points: int, k: int):
    """The measured points' stride, their k nearest neighbours (M, k) and edge lengths (M, k) in
    ``before`` (P, 3) (idx and lengths None below two points): ``edge_distortion``'s half that
    does not depend on where the points went."""
    before = np.asarray(before, dtype=np.float64)
    step = max(1, -(-len(before) // n_points)) if n_points else 1
    b = before[::step]
    if len(b) < 2:
        return step, None, None
    dist, idx = cKDTree(b).query(b, k=min(k, len(b) - 1) + 1)
    return step, idx[:, 1:], dist[:, 1:]


def _edge_change(after: np.ndarray, step: int, idx, l0) -> np.ndarray:
    """|l' - l| / l of the edges ``_edge_neighbours`` found, the points moved to ``after``."""
    if idx is None:
        return np.zeros(0)
    a = np.asarray(after, dtype=np.float64)[::step]
    l1 = np.linalg.norm(a[idx] - a[:, None, :], axis=2)
    keep = l0 > 1e-9
    return (np.abs(l1 - l0)[keep] / l0[keep]).ravel()


class DeformFrame:
    """One cloud's deformation graph, ready to deform it towards any handle targets.

    Everything that depends only on the cloud and its handles in the cloud's pose is found once
    (nodes, neighbourhoods, every point's and handle's blending, the linear part of the normal
    equations and its factor's pattern), so a captured frame that several splices replace is
    set up once and solved per target (``deform``); the result is the one ``embedded_deform``
    gives, bit for bit.

    Parameters
    ----------
    points : ndarray of shape (P, 3)
        The cloud (metres).  Not modified.
    handles_src : ndarray of shape (H, 3)
        Handle positions in the cloud's pose (e.g. ``skeleton_handles`` of its skeleton).
    params : DeformParams
    skeleton : (ndarray of shape (J, 3), ndarray of shape (B, 2) int), optional
        The cloud's own skeleton and its bones, for ``params.skeleton_aware`` neighbourhoods.
    """

    def __init__(self, points: np.ndarray, handles_src: np.ndarray, params: DeformParams = DeformParams(), *,
                 skeleton: tuple[np.ndarray, np.ndarray] | None = None):
        if not isinstance(params, DeformParams):
            raise TypeError(f"params must be a DeformParams, got {type(params).__name__}")
        pts = np.asarray(points)
        h = np.asarray(handles_src, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise ValueError(f"points must have shape (P, 3), got {pts.shape}")
        if h.ndim != 2 or h.shape[1] != 3:
            raise ValueError(f"handles_src must have shape (H, 3), got {h.shape}")
        if len(h) == 0:
            raise ValueError("embedded_deform needs at least one handle")
        if not (np.isfinite(pts).all() and np.isfinite(h).all()):
            raise ValueError("points and handles must be finite (no NaN or infinite coordinates)")
        if len(pts) < 3:
            raise ValueError(f"a cloud of {len(pts)} points is too small to deform; give at least 3")

        g = sample_nodes(pts, params)
        N = len(g)
        kn = min(params.node_neighbors, N - 1)
        label = None
        if params.skeleton_aware and skeleton is not None and len(skeleton[1]):
            label, allowed = bone_labels(skeleton[0], np.asarray(skeleton[1], dtype=np.int64).reshape(-1, 2))
            glab = label(g)
            d2 = ((g[:, None, :] - g[None, :, :]) ** 2).sum(-1)
            d2[~allowed[glab][:, glab]] = np.inf
            np.fill_diagonal(d2, np.inf)
            nb = np.argsort(d2, axis=1)[:, :kn]
            ok = np.isfinite(np.take_along_axis(d2, nb, axis=1))
            edges = np.stack([np.repeat(np.arange(N), kn)[ok.ravel()], nb.ravel()[ok.ravel()]], axis=1).astype(np.int64)
            hidx, hw = blend(g, h, params.point_neighbors, (label(h), glab, allowed))
        else:
            _, nb = cKDTree(g).query(g, k=kn + 1)
            edges = np.stack([np.repeat(np.arange(N), kn), nb[:, 1:].ravel()], axis=1).astype(np.int64)
            hidx, hw = blend(g, h, params.point_neighbors)

        self.Jl, self.c_reg, self.n_reg = _linear_jacobian(g, edges, hidx, hw, h, params)
        A_lin = (self.Jl.T @ self.Jl).tocsr()
        self.A_lin = A_lin

        # points follow the same nodes whatever the maps: blend them once, and bound how far a step
        # moves any point by how far each node reaches
        self.pidx, self.pw = blend(g, pts, params.point_neighbors, (label(pts), glab, allowed) if label is not None else None)
        reach = np.zeros(N)
        node_reach(np.ascontiguousarray(pts, dtype=np.float64), g, self.pidx, reach)
        node_reach(h, g, hidx, reach)
        self.reach = reach
        self.diag_lin = A_lin.diagonal()
        self.solver = SPDSolver(A_lin)
        # the edges whose change of length measures distortion, found once for every target
        self.edges = _edge_neighbours(pts, params.distortion_points, params.distortion_neighbors) if params.distortion_points else None
        self.pts, self.h, self.g, self.hidx, self.hw, self.params = pts, h, g, hidx, hw, params

    def deform(self, handles_dst: np.ndarray) -> tuple[np.ndarray, DeformReport]:
        """The cloud deformed so that its handles move to ``handles_dst`` (H, 3); see ``embedded_deform``."""
        q = np.asarray(handles_dst, dtype=np.float64)
        h, g, params = self.h, self.g, self.params
        if q.shape != h.shape:
            raise ValueError(f"handles_src and handles_dst must both have shape (H, 3), got {h.shape} and {q.shape}")
        if not np.isfinite(q).all():
            raise ValueError("points and handles must be finite (no NaN or infinite coordinates)")
        N = len(g)
        Jl, solver = self.Jl, self.solver
        cl = _linear_constant(g, self.hidx, self.hw, q, self.c_reg, params)
        b_lin = Jl.T @ cl
        x = np.zeros((N, 12))
        x[:, [0, 4, 8]] = 1.0  # R = I, t = 0
        # Gauss-Newton with Levenberg damping, compiled (``deform_gn``): each iteration solves the
        # SPD normal equations in node blocks (``deform_ldl``; the ordering and the factor's
        # pattern found once a cloud), damps more and retries a step that raises the energy
        # (large rotations), and once a step moves no point more than ``newton_below`` adds
        # E_rot's second-order terms (exact Newton steps; only such a matrix can be singular,
        # which damps more instead)
        A = self.A_lin
        its, stop, last_step, ok = gauss_newton(
            x, Jl.indptr, Jl.indices, Jl.data, cl, A.indptr, A.indices, A.data, b_lin, self.reach, self.diag_lin,
            solver.base, solver.step_of, solver.slot, solver.cp, solver.ci, solver.perm, _ROT_HESS,
            float(params.w_rot), float(params.damping), int(params.iterations), float(params.tolerance),
            float(params.step_tolerance), float(params.newton_below))
        if not ok:
            raise RuntimeError("the normal equations are singular")
        stop = STOPS[stop]

        R, t = _unpack(x)
        pts = self.pts
        out = apply_maps(pts, g, R, t, self.pidx, self.pw)
        hd = apply_maps(h, g, R, t, self.hidx, self.hw)
        res = np.linalg.norm(hd - q, axis=1)
        rr, Jr = np.empty((N, 6)), np.empty((N, 6, 9))
        rot_terms(x, rr, Jr)
        rl = Jl @ x.ravel() + cl
        if params.distortion_points:
            dist = _edge_change(out, *self.edges)
            dmean = float(dist.mean()) if dist.size else float("nan")
            dp95 = float(np.percentile(dist, 95)) if dist.size else float("nan")
        else:
            dmean = dp95 = float("nan")
        n_reg = self.n_reg
        report = DeformReport(
            n_nodes=N,
            iterations=its,
            e_rot=float((rr**2).sum()),
            e_reg=float((rl[:n_reg] ** 2).sum() / params.w_reg) if params.w_reg else 0.0,
            e_con=float((rl[n_reg:] ** 2).sum() / params.w_con),
            handle_shift_mean=float(np.linalg.norm(q - h, axis=1).mean()),
            handle_residual_mean=float(res.mean()),
            handle_residual_max=float(res.max()),
            edge_distortion_mean=dmean,
            edge_distortion_p95=dp95,
            stop=stop,
            last_step=last_step,
        )
        return out.astype(np.float32), report


def embedded_deform(
    points: np.ndarray,
    handles_src: np.ndarray,
    handles_dst: np.ndarray,
    params: DeformParams = DeformParams(),
    *,
    skeleton: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, DeformReport]:
    """Deform a cloud so that handles move to their targets while local shape is kept.

    Parameters
    ----------
    points : ndarray of shape (P, 3)
        The cloud (metres).  Not modified.
    handles_src : ndarray of shape (H, 3)
        Handle positions in the cloud's pose (e.g. ``skeleton_handles`` of its skeleton).
    handles_dst : ndarray of shape (H, 3)
        Where each handle must go.
    params : DeformParams
    skeleton : (ndarray of shape (J, 3), ndarray of shape (B, 2) int), optional
        The cloud's own skeleton and its bones, for ``params.skeleton_aware`` neighbourhoods.

    Returns
    -------
    deformed : ndarray of shape (P, 3), float32
        The deformed cloud, point for point.
    report : DeformReport
        Handle residual, edge-length distortion, energies, iterations.
    """
    # the inputs are checked by DeformFrame (points, handles_src, params) and deform (handles_dst)
    return DeformFrame(points, handles_src, params, skeleton=skeleton).deform(handles_dst)
