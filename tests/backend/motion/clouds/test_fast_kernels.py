"""The faster kernels of the clouds' session-scale build give what the straightforward ones gave
(issue 16); the viewer package's are in io/viewer_package/test_viewer_package_kernels.py.

* the pruned exemplar search picks the same best exemplars as a full coarse grid;
* the frame solver of Embedded Deformation solves the normal equations as scipy does, Newton
  matrices that are not positive definite included, and says so for a singular one.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from kinegraph.motion.clouds import exemplar_index, fit_error, fit_kernels, fitting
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


def test_frame_solver_matches_a_direct_sparse_solve(prepared):
    from kinegraph.motion.clouds import deform_ldl, deform_splices

    m = prepared[0]
    f = int(np.flatnonzero(m.valid)[40])
    caught = []
    real = deform_ldl.SPDSolver.solve

    def spy(self, blocks, lam, b):
        x = real(self, blocks, lam, b)
        caught.append((self, blocks.copy(), lam, b.copy(), x))
        return x

    deform_ldl.SPDSolver.solve = spy
    try:
        deform_splices.deform_frame_cloud(m.cloud(f), m.joints[f], m.joints[f + 6], preset("default").deform, mask=m.joint_conf[f] > 0)
    finally:
        deform_ldl.SPDSolver.solve = real
    assert caught
    for solver, blocks, lam, b, x in caught:
        n = solver.n
        N = n // 12
        bi = (12 * np.arange(N))[:, None, None] + np.arange(9)[None, :, None] + np.zeros((1, 1, 9), np.int64)
        B = sp.csr_matrix((blocks.ravel(), (bi.ravel(), bi.transpose(0, 2, 1).ravel())), shape=(n, n))
        lin = solver.A_lin
        A = lin + B + lam * sp.identity(n)
        ref = spsolve(A.tocsc(), b)
        assert np.abs(x - ref).max() <= 1e-9 * max(1.0, np.abs(ref).max())
        # an indefinite matrix (a Newton step far from the minimum) is solved too, without pivoting
        flip = blocks.copy()
        flip[:, 0, 0] = -3.0 * np.abs(flip[:, 0, 0]) - 1.0
        xi = solver.solve(flip, lam, b)
        Bi = sp.csr_matrix((flip.ravel(), (bi.ravel(), bi.transpose(0, 2, 1).ravel())), shape=(n, n))
        Ai = (lin + Bi + lam * sp.identity(n)).tocsc()
        assert np.abs(Ai @ xi - b).max() <= 1e-8 * max(1.0, np.abs(b).max())
    # a singular matrix: RuntimeError, as SuperLU raised (embedded_deform damps more and retries)
    solver = caught[0][0]
    zero = sp.csr_matrix((solver.n, solver.n))
    empty = deform_ldl.SPDSolver(zero + sp.identity(solver.n, format="csr") * 0.0, bi, bi.transpose(0, 2, 1))
    with pytest.raises(RuntimeError, match="singular"):
        empty.solve(np.zeros_like(caught[0][1]), 0.0, np.ones(solver.n))
