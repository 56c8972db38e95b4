"""The Gauss-Newton / Levenberg-Marquardt iterations of Embedded Deformation (``deform``), compiled.

One frame's iterations (``gauss_newton``) in one numba kernel: the E_rot residuals of every
node's map and their 9 x 9 normal-equation blocks, the gradient (A_lin x + b_lin, plus E_rot's),
the block L D L^T solve (``deform_ldl``), the step bound, the energy of the trial maps and the
damping rule, as ``deform.DeformFrame.deform`` describes them. In Python with numpy and
scipy.sparse the same loop spent about a third of a frame's time outside the kernels, holding
the GIL while the other deformation thread waited for it.

Arrays in, arrays out; the sums run in index order (numpy's pairwise sums and einsum may round
the last bit differently, so energies agree to rounding, not bit for bit).
"""

from __future__ import annotations

import numba
import numpy as np

from kinegraph.motion.clouds.deform_ldl import BLOCK, factor_solve

#: why the iterations stopped (``DeformReport.stop``)
STOPS = ("iterations", "energy", "step")


def rot_hessians() -> np.ndarray:
    """(6, 9, 9) constant Hessians of the six E_rot residuals w.r.t. (c1, c2, c3), the columns of R."""
    H = np.zeros((6, 9, 9))
    eye = np.eye(3)
    for a, (i, j) in enumerate(((0, 1), (0, 2), (1, 2))):  # c_i . c_j
        H[a, 3 * i : 3 * i + 3, 3 * j : 3 * j + 3] = eye
        H[a, 3 * j : 3 * j + 3, 3 * i : 3 * i + 3] = eye
    for a in range(3):  # c_a . c_a - 1
        H[3 + a, 3 * a : 3 * a + 3, 3 * a : 3 * a + 3] = 2.0 * eye
    return H


@numba.njit(cache=True, nogil=True)
def rot_terms(x, r, J):
    """E_rot residuals r (N, 6) and their Jacobians J (N, 6, 9) of maps x (N, 12), in place.

    Residuals c1.c2, c1.c3, c2.c3, c1.c1 - 1, c2.c2 - 1, c3.c3 - 1 of R's columns c1..c3
    (x[n, 3c + row] = R[row, c])."""
    N = x.shape[0]
    for n in range(N):
        d12 = 0.0
        d13 = 0.0
        d23 = 0.0
        d11 = 0.0
        d22 = 0.0
        d33 = 0.0
        for e in range(3):
            a, b, c = x[n, e], x[n, 3 + e], x[n, 6 + e]
            d12 += a * b
            d13 += a * c
            d23 += b * c
            d11 += a * a
            d22 += b * b
            d33 += c * c
        r[n, 0], r[n, 1], r[n, 2] = d12, d13, d23
        r[n, 3], r[n, 4], r[n, 5] = d11 - 1.0, d22 - 1.0, d33 - 1.0
        for a in range(6):
            for e in range(9):
                J[n, a, e] = 0.0
        for e in range(3):
            c1, c2, c3 = x[n, e], x[n, 3 + e], x[n, 6 + e]
            J[n, 0, e], J[n, 0, 3 + e] = c2, c1
            J[n, 1, e], J[n, 1, 6 + e] = c3, c1
            J[n, 2, 3 + e], J[n, 2, 6 + e] = c3, c2
            J[n, 3, e] = 2.0 * c1
            J[n, 4, 3 + e] = 2.0 * c2
            J[n, 5, 6 + e] = 2.0 * c3


@numba.njit(cache=True, nogil=True, inline="always")
def _csr_matvec(p, ind, val, x, out):
    for i in range(p.shape[0] - 1):
        s = 0.0
        for q in range(p[i], p[i + 1]):
            s += val[q] * x[ind[q]]
        out[i] = s


@numba.njit(cache=True, nogil=True)
def _energy(x, Jp, Ji, Jx, cl, w_rot, r, J, rl):
    """w_rot E_rot + |Jl x + cl|^2 of maps x (N, 12); r, J, rl are scratch (rot residuals and
    Jacobians, linear residuals)."""
    rot_terms(x, r, J)
    er = 0.0
    for n in range(r.shape[0]):
        for a in range(6):
            er += r[n, a] * r[n, a]
    _csr_matvec(Jp, Ji, Jx, x.ravel(), rl)
    el = 0.0
    for i in range(rl.shape[0]):
        v = rl[i] + cl[i]
        el += v * v
    return w_rot * er + el


@numba.njit(cache=True, nogil=True)
def gauss_newton(x, Jp, Ji, Jx, cl, Ap, Ai, Ax, b_lin, reach, diag_lin, base, step_of, slot, cp, ci, perm, hess,
                 w_rot, damping, iterations, tolerance, step_tol, newton_below):
    """Iterate maps x (N, 12) in place towards the minimum of the frame's energy.

    Returns (iterations, stop, last_step, ok): ``stop`` indexes ``STOPS``; ``ok`` is False when a
    Gauss-Newton matrix was exactly singular (the caller raises, as the solver did).
    """
    N = x.shape[0]
    n = N * BLOCK
    r = np.empty((N, 6))
    J = np.empty((N, 6, 9))
    rl = np.empty(cl.shape[0])
    H = np.empty((N, 9, 9))
    JtJ = np.empty((N, 9, 9))
    Jtr = np.empty((N, 9))
    grad = np.empty(n)
    x_new = np.empty_like(x)
    e_prev = _energy(x, Jp, Ji, Jx, cl, w_rot, r, J, rl)
    lam = damping
    its = 0
    stop = 0
    last_step = 0.0
    newton = False
    while its < iterations:
        its += 1
        rot_terms(x, r, J)
        for m in range(N):
            for i in range(9):
                s = 0.0
                for a in range(6):
                    s += J[m, a, i] * r[m, a]
                Jtr[m, i] = s * w_rot
                for j in range(9):
                    s = 0.0
                    for a in range(6):
                        s += J[m, a, i] * J[m, a, j]
                    JtJ[m, i, j] = s * w_rot
                    if newton:
                        h = 0.0
                        for a in range(6):
                            h += r[m, a] * hess[a, i, j]
                        H[m, i, j] = JtJ[m, i, j] + h * w_rot
                    else:
                        H[m, i, j] = JtJ[m, i, j]
        _csr_matvec(Ap, Ai, Ax, x.ravel(), grad)
        for i in range(n):
            grad[i] += b_lin[i]
        for m in range(N):
            for i in range(9):
                grad[BLOCK * m + i] += Jtr[m, i]
        for i in range(n):
            grad[i] = -grad[i]
        # (A_lin + blocks) + lam I, factored in node blocks
        dx, ok = factor_solve(base, step_of, slot, cp, ci, perm, H, lam, grad)
        if not ok:
            if not newton:
                return its, stop, last_step, False
            lam = max(lam, 1e-6) * 10.0
            continue
        delta = dx
        # no point or handle moves further than this (a point's move blends its nodes' moves)
        step = 0.0
        for m in range(N):
            sr = 0.0
            for i in range(9):
                sr += delta[BLOCK * m + i] ** 2
            st_ = 0.0
            for i in range(9, 12):
                st_ += delta[BLOCK * m + i] ** 2
            step = max(step, np.sqrt(st_) + np.sqrt(sr) * reach[m])
        for m in range(N):
            for i in range(BLOCK):
                x_new[m, i] = x[m, i] + delta[BLOCK * m + i]
        e = _energy(x_new, Jp, Ji, Jx, cl, w_rot, r, J, rl)
        if not e <= e_prev:  # overshoot (large rotations): damp more and retry (Levenberg-Marquardt)
            if step_tol > 0 and step <= step_tol:  # a step that moves nothing and still does not help: at the minimum
                stop = 2
                break
            lam = max(lam, 1e-6) * 10.0
            continue
        small = step_tol > 0 and step <= step_tol
        if small:  # a step shrunk by heavy damping (after rejected steps) says nothing about convergence
            dmin = 1e300
            for m in range(N):
                for i in range(BLOCK):
                    d = diag_lin[BLOCK * m + i] + (JtJ[m, i, i] if i < 9 else 0.0)
                    dmin = min(dmin, d)
            small = lam <= 1e-2 * dmin
        newton = newton or (newton_below > 0 and step <= newton_below)
        x[:, :] = x_new
        lam = max(damping, lam / 10.0)
        last_step = step
        done = e_prev - e <= tolerance * max(e_prev, 1e-30)
        e_prev = e
        if small:
            stop = 2
            break
        if done:
            stop = 1
            break
    return its, stop, last_step, True
