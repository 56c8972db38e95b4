"""The faster kernels of the clouds' session-scale build give what the straightforward ones gave
(issue 16); the viewer package's are in io/viewer_package/test_viewer_package_kernels.py.

* the pruned exemplar search picks the same best exemplars as a full coarse grid;
* the frame solver of Embedded Deformation solves the normal equations as scipy does, Newton
  matrices that are not positive definite included, and says so for a singular one;
* the deformation graph's blending and bone labeller give, bit for bit, what a full numpy scan
  gives: equally distant nodes and equally near bones to the earlier one, labels with too few
  (or too distant) nodes falling back to all nodes, serial and parallel kernels alike.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from kinegraph.motion.clouds import deform_graph, exemplar_index, fit_error, fit_kernels, fitting
from kinegraph.motion.params import preset


@pytest.fixture
def prepared(paper4_prepared):
    return paper4_prepared


def _pool(motions):
    sk = np.concatenate([m.joints[m.valid] for m in motions]).astype(np.float32)
    mask = np.concatenate([fit_error.joint_mask(m)[m.valid] for m in motions])
    return sk, mask


@pytest.mark.parametrize("distance,align", [("bone", "raw"), ("joint", "raw"), ("bone", "root")])
def test_pruned_exemplar_search_picks_what_the_full_grid_picks(prepared, distance, align):
    sk, mask = _pool(prepared)
    mask = mask.copy()
    mask[::7, 11] = False  # some exemplars miss a joint: they must not share a leader with full ones
    use_bones = distance == "bone"
    bones = np.asarray(fitting.KINECT_V1_BONES, np.int64) if use_bones else np.zeros((0, 2), np.int64)
    rng = np.random.default_rng(3)
    m = prepared[1]
    frames = np.flatnonzero(m.valid)[::9]
    subs = fitting._coarse_subsets(m, frames, 64, rng)
    if align == "root":
        sub_shift = np.ascontiguousarray(m.joints[frames, 0, :], np.float32)
        skel_shift = np.ascontiguousarray(sk[:, 0, :], np.float32)
    else:
        sub_shift = np.zeros((len(frames), 3), np.float32)
        skel_shift = np.zeros((len(sk), 3), np.float32)
    grid = np.nan_to_num(fit_kernels.fit_grid_kernel(subs, sub_shift, sk, mask, skel_shift, bones, use_bones), nan=np.inf)
    k = 8
    index = exemplar_index.ExemplarIndex(sk, mask, skel_shift)
    assert len(index.leaders) < len(sk) / 2, "poses a few centimetres apart share a leader"
    best, vals = index.topk(subs, sub_shift, bones, use_bones, k)
    ref = np.sort(grid, axis=1)[:, :k]
    np.testing.assert_array_equal(vals, ref)
    np.testing.assert_array_equal(np.take_along_axis(grid, best, axis=1), vals)


def _frame(prepared, params):
    """A real frame's deformation graph (``DeformFrame``) and handle targets 6 frames later."""
    from kinegraph.motion.clouds.deform import DeformFrame, skeleton_handles
    from kinegraph.motion.joints import KINECT_V1_BONES

    m = prepared[0]
    f = int(np.flatnonzero(m.valid)[40])
    mask = m.joint_conf[f] > 0
    hs, hd = skeleton_handles(m.joints[f], m.joints[f + 6], per_bone=params.bone_samples, mask=mask)
    bones = np.asarray(KINECT_V1_BONES, np.int64)
    bones = bones[mask[bones[:, 0]] & mask[bones[:, 1]]]
    return DeformFrame(np.asarray(m.cloud(f)), hs, params, skeleton=(np.asarray(m.joints[f]), bones)), hd


def test_frame_solver_matches_a_direct_sparse_solve(prepared):
    from kinegraph.motion.clouds import deform_ldl
    from kinegraph.motion.clouds.deform_gn import rot_terms

    frame, _ = _frame(prepared, preset("default").deform)
    solver = frame.solver
    n = solver.n
    N = n // 12
    rng = np.random.default_rng(0)
    # E_rot's blocks at maps near the identity (as in the iterations), damping, a right-hand side
    x = np.zeros((N, 12))
    x[:, [0, 4, 8]] = 1.0
    x += rng.normal(0, 0.05, x.shape)
    r, J = np.empty((N, 6)), np.empty((N, 6, 9))
    rot_terms(x, r, J)
    blocks = np.einsum("nai,naj->nij", J, J)
    lam, b = 1e-6, rng.normal(size=n)
    bi = (12 * np.arange(N))[:, None, None] + np.arange(9)[None, :, None] + np.zeros((1, 1, 9), np.int64)
    bj = bi.transpose(0, 2, 1)

    def matrix(bl):
        B = sp.csr_matrix((bl.ravel(), (bi.ravel(), bj.ravel())), shape=(n, n))
        return (solver.A_lin + B + lam * sp.identity(n)).tocsc()

    xs = solver.solve(blocks, lam, b)
    ref = spsolve(matrix(blocks), b)
    assert np.abs(xs - ref).max() <= 1e-9 * max(1.0, np.abs(ref).max())
    # an indefinite matrix (a Newton step far from the minimum) is solved too, without pivoting
    flip = blocks.copy()
    flip[:, 0, 0] = -3.0 * np.abs(flip[:, 0, 0]) - 1.0
    xi = solver.solve(flip, lam, b)
    assert np.abs(matrix(flip) @ xi - b).max() <= 1e-8 * max(1.0, np.abs(b).max())
    # a singular matrix: RuntimeError, as SuperLU raised (the iterations damp more and retry)
    empty = deform_ldl.SPDSolver(sp.csr_matrix((n, n)))
    with pytest.raises(RuntimeError, match="singular"):
        empty.solve(np.zeros_like(blocks), 0.0, np.ones(n))


def _reference_iterations(frame, q, params):
    """The Gauss-Newton / Levenberg-Marquardt loop of ``DeformFrame.deform`` in plain numpy and
    scipy.sparse (as it was written before it was compiled): maps, iterations, stop."""
    from kinegraph.motion.clouds.deform import _linear_constant
    from kinegraph.motion.clouds.deform_gn import rot_hessians, rot_terms

    N = len(frame.g)
    Jl, A = frame.Jl, frame.A_lin
    cl = _linear_constant(frame.g, frame.hidx, frame.hw, q, frame.c_reg, params)
    b_lin = Jl.T @ cl
    rcols = (12 * np.arange(N))[:, None] + np.arange(9)
    hess = rot_hessians()

    def terms(x):
        r, J = np.empty((N, 6)), np.empty((N, 6, 9))
        rot_terms(x, r, J)
        return r, J

    def energy(x):
        r, _ = terms(x)
        return params.w_rot * (r**2).sum() + ((Jl @ x.ravel() + cl) ** 2).sum()

    x = np.zeros((N, 12))
    x[:, [0, 4, 8]] = 1.0
    e_prev, lam, its, stop, newton = energy(x), params.damping, 0, "iterations", False
    while its < params.iterations:
        its += 1
        r, J = terms(x)
        JtJ = np.einsum("nai,naj->nij", J, J) * params.w_rot
        H = JtJ + np.einsum("na,aij->nij", r, hess) * params.w_rot if newton else JtJ
        grad = A @ x.ravel() + b_lin
        grad[rcols] += np.einsum("nai,na->ni", J, r) * params.w_rot
        try:
            delta = frame.solver.solve(H, lam, -grad).reshape(N, 12)
        except RuntimeError:
            lam = max(lam, 1e-6) * 10.0
            continue
        step = float((np.linalg.norm(delta[:, 9:], axis=1) + np.linalg.norm(delta[:, :9], axis=1) * frame.reach).max())
        e = energy(x + delta)
        if not e <= e_prev:
            if params.step_tolerance > 0 and step <= params.step_tolerance:
                stop = "step"
                break
            lam = max(lam, 1e-6) * 10.0
            continue
        small = params.step_tolerance > 0 and step <= params.step_tolerance
        if small:
            d = frame.diag_lin.reshape(N, 12).copy()
            d[:, :9] += np.einsum("nii->ni", JtJ)
            small = lam <= 1e-2 * d.min()
        newton = newton or (params.newton_below > 0 and step <= params.newton_below)
        x, lam = x + delta, max(params.damping, lam / 10.0)
        done = e_prev - e <= params.tolerance * max(e_prev, 1e-30)
        e_prev = e
        if small or done:
            stop = "step" if small else "energy"
            break
    return x, its, stop


@pytest.mark.parametrize("name", ["default", "paper"])
def test_compiled_iterations_follow_the_numpy_loop(prepared, name):
    # the product's three capped iterations, and the paper's run to convergence with Newton steps
    from kinegraph.motion.clouds.deform import _unpack
    from kinegraph.motion.clouds.deform_graph import apply_maps

    params = preset(name).deform
    frame, q = _frame(prepared, params)
    x_ref, its_ref, stop_ref = _reference_iterations(frame, q, params)
    out, rep = frame.deform(q)
    assert (rep.iterations, rep.stop) == (its_ref, stop_ref)
    R, t = _unpack(x_ref)
    ref = apply_maps(frame.pts, frame.g, R, t, frame.pidx, frame.pw).astype(np.float32)
    assert np.abs(out - ref).max() <= 1e-6  # metres: the sums' rounding, not the method
    if name == "paper":
        assert rep.iterations > 3 and rep.stop != "iterations"


def _sq(v, g):
    """(V, N) squared distances, summed in the kernels' order."""
    v = np.asarray(v, np.float64)
    return (v[:, None, 0] - g[None, :, 0]) ** 2 + (v[:, None, 1] - g[None, :, 1]) ** 2 + (v[:, None, 2] - g[None, :, 2]) ** 2


def _blend_reference(g, v, k, labels=None):
    k = min(k, len(g) - 1)
    D = _sq(v, g)
    idx = np.zeros((len(v), k), np.int64)
    w = np.zeros((len(v), k))
    for i, d in enumerate(D):
        js = np.arange(len(g))
        if labels is not None:
            vl, gl, al = labels
            mine = js[al[vl[i], gl]]
            o = mine[np.argsort(d[mine], kind="stable")][: k + 1]  # ties: the earlier node
            if len(o) == k + 1 and d[o[0]] <= 4.0 * d.min() + 1e-12:
                js = o
        o = js[np.argsort(d[js], kind="stable")][: k + 1]
        dmax = max(np.sqrt(d[o[k]]), 1e-12)
        x = [(1.0 - np.sqrt(d[j]) / dmax) ** 2 for j in o[:k]]
        s = 0.0
        for xm in x:
            s += xm
        idx[i] = o[:k]
        w[i] = [xm / s if s > 0 else 1.0 / k for xm in x]
    return idx, w


def _tied_nodes_and_points(rng):
    """Nodes on a unit grid (some twice) and points on a half grid: many exactly equal distances."""
    g = np.stack(np.meshgrid(np.arange(5.0), np.arange(5.0), np.arange(4.0), indexing="ij"), -1).reshape(-1, 3)
    g = np.concatenate([g, g[[7, 33, 61]]])  # a few nodes twice: equal distances, later index
    g = g[rng.permutation(len(g))]
    v = rng.integers(-2, 11, size=(3000, 3)) * 0.5
    v = v[np.lexsort(v.T[::-1])]  # neighbours in order (the kernel's bound from the last pick)...
    v[::5] = v[rng.permutation(len(v))[: len(v[::5])]]  # ...and some jumps
    return g, v.astype(np.float32)


@pytest.mark.parametrize("with_labels", [False, True])
def test_blend_matches_a_full_scan_ties_and_fallbacks_included(with_labels):
    rng = np.random.default_rng(5)
    g, v = _tied_nodes_and_points(rng)
    labels = None
    if with_labels:
        L = 6
        gl = rng.integers(0, L, len(g))
        gl[gl == 5] = 4
        gl[:2] = 5  # label 5 has two nodes: fewer than k + 1, its positions use all nodes
        al = rng.random((L, L)) < 0.3
        al = al | al.T | np.eye(L, dtype=bool)
        al[5, :5] = al[:5, 5] = False
        al[3] = False
        al[3, 3] = True
        far = np.flatnonzero(gl == 3)
        g[far] += 40.0  # label 3's nodes far from its positions: the 4 x d_any rule falls back
        labels = (rng.integers(0, L, len(v)), gl, al)
    ref = _blend_reference(g, v, 4, labels)
    if with_labels:  # both fallbacks happen, and restricted picks too
        vl = labels[0]
        assert (vl == 5).any() and (vl == 3).any() and not np.isin(ref[0][vl == 3], far).any()
    assert (np.diff(np.sort(_sq(v, g), axis=1)[:, :6], axis=1) == 0).any(axis=1).mean() > 0.3, "many ties"
    for parallel in (False, True):
        idx, w = deform_graph.blend(g, v, 4, labels, parallel=parallel)
        np.testing.assert_array_equal(idx, ref[0])
        np.testing.assert_array_equal(w.view(np.int64), ref[1].view(np.int64))  # bit for bit
    idx, w = deform_graph.blend(g, v, 4, labels)
    np.testing.assert_array_equal(idx, ref[0])
    # few nodes: k shrinks to N - 1
    np.testing.assert_array_equal(deform_graph.blend(g[:3], v, 4)[0], _blend_reference(g[:3], v, 4)[0])


def test_bone_labels_pick_the_first_of_equally_near_bones():
    rng = np.random.default_rng(8)
    joints = rng.normal(size=(8, 3))
    joints[6] = joints[5]  # a bone of zero length
    bones = np.array([[0, 1], [1, 2], [2, 3], [1, 4], [4, 5], [5, 6], [0, 1], [3, 7], [2, 3]], np.int64)
    label, share = deform_graph.bone_labels(joints, bones)
    v = np.concatenate([rng.normal(size=(5000, 3)), joints, (joints[0] + joints[1])[None] / 2])
    a = joints[bones[:, 0]]
    u = joints[bones[:, 1]] - a
    uu = (u * u).sum(1)
    inv = np.where(uu > 0, 1.0 / np.where(uu > 0, uu, 1.0), 0.0)
    wv = v[:, None, :] - a[None]
    t = np.minimum(np.maximum((wv[..., 0] * u[:, 0] + wv[..., 1] * u[:, 1] + wv[..., 2] * u[:, 2]) * inv, 0.0), 1.0)
    dv = wv - t[..., None] * u[None]
    d = dv[..., 0] * dv[..., 0] + dv[..., 1] * dv[..., 1] + dv[..., 2] * dv[..., 2]
    ref = np.argmin(d, axis=1)  # the first of equal minima
    got = label(v)
    np.testing.assert_array_equal(got, ref)
    assert (got == 0).any() and not (got == 6).any() and not (got == 8).any(), "duplicated bones: the first wins"
    assert share[0, 6] and share[0, 1] and not share[0, 7]


def test_apply_maps_serial_and_parallel_agree():
    rng = np.random.default_rng(2)
    g, v = _tied_nodes_and_points(rng)
    idx, w = deform_graph.blend(g, v, 4)
    R = np.eye(3) + 0.1 * rng.normal(size=(len(g), 3, 3))
    t = rng.normal(size=(len(g), 3))
    ser = deform_graph.apply_maps(v, g, R, t, idx, w, parallel=False)
    np.testing.assert_array_equal(ser, deform_graph.apply_maps(v, g, R, t, idx, w, parallel=True))
    np.testing.assert_array_equal(ser, deform_graph.apply_maps(v, g, R, t, idx, w))
    ref = np.einsum("vm,vmrc,vmc->vr", w, R[idx], v[:, None, :] - g[idx]) + np.einsum("vm,vmr->vr", w, g[idx] + t[idx])
    assert np.abs(ser - ref).max() < 1e-9


def test_farthest_points_match_a_numpy_reference_ties_included():
    from kinegraph.motion.clouds.deform_graph import _farthest_points

    def reference(p, n):
        d = np.full(len(p), 1e30)
        cur = int(np.argmin(((p - p.mean(axis=0)) ** 2).sum(axis=1)))
        out = []
        for _ in range(n):
            out.append(cur)
            d = np.minimum(d, ((p - p[cur]) ** 2).sum(axis=1))
            cur = int(np.argmax(d)) if d.max() > 0 else 0  # the first of equally far points
        return np.array(out)

    grid = np.stack(np.meshgrid(np.arange(6.0), np.arange(5.0), np.arange(3.0)), -1).reshape(-1, 3)  # many exact ties
    rng = np.random.default_rng(3)
    for p, n in ((grid, 40), (rng.normal(size=(700, 3)), 100), (np.zeros((20, 3)), 5), (np.repeat(grid[:4], 3, axis=0), 12)):
        np.testing.assert_array_equal(_farthest_points(np.ascontiguousarray(p), n), reference(p, n))
