"""Exact ray casting of capsules and ellipsoids from a pinhole depth camera (numba).

Each primitive is intersected only with the rays inside its projected bounding box; the
nearest hit per pixel wins, which is what gives self-occlusion.  The camera sits at the
origin looking along +z; the ray of pixel (u, v) is (rx[u], ry[v], 1), so a hit's ray
parameter along that unnormalised direction is its depth z.

Symbols: C capsules, E ellipsoids, H x W image.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, inline="always")
def _bbox(lo, hi, fx, fy, cx, cy, W, H):
    """Pixel bounding box (u0, u1, v0, v1), inclusive-exclusive, of a camera-space AABB."""
    u0, u1, v0, v1 = 1e30, -1e30, 1e30, -1e30
    for i in range(8):
        x = lo[0] if (i & 1) == 0 else hi[0]
        y = lo[1] if (i & 2) == 0 else hi[1]
        z = lo[2] if (i & 4) == 0 else hi[2]
        if z <= 1e-3:
            return 0, W, 0, H
        u = fx * x / z + cx
        v = -fy * y / z + cy
        u0 = min(u0, u)
        u1 = max(u1, u)
        v0 = min(v0, v)
        v1 = max(v1, v)
    iu0 = max(0, int(math.floor(u0)))
    iu1 = min(W, int(math.ceil(u1)) + 1)
    iv0 = max(0, int(math.floor(v0)))
    iv1 = min(H, int(math.ceil(v1)) + 1)
    return iu0, iu1, iv0, iv1


@numba.njit(cache=True, inline="always")
def _cap_hit(dx, dy, dz, ocx, ocy, ocz, ococ, rr, r):
    """A unit ray from the camera against a capsule's end-cap sphere (radius r, centre -oc):
    the ray parameter of the nearer hit (-1 when it misses) and the unit normal there."""
    bb = dx * ocx + dy * ocy + dz * ocz
    hh = bb * bb - (ococ - rr)
    if hh > 0.0:
        t = -bb - math.sqrt(hh)
        return t, (ocx + t * dx) / r, (ocy + t * dy) / r, (ocz + t * dz) / r
    return -1.0, 0.0, 0.0, 0.0


@numba.njit(cache=True)
def raycast(cap_a, cap_b, cap_r, cap_part, ell_c, ell_R, ell_s, ell_part, rx, ry, fx, fy, cx, cy):
    """Nearest-hit depth, part and incidence cosine of every pixel.

    Parameters
    ----------
    cap_a, cap_b : ndarray of shape (C, 3), float64
        Capsule axis end points, metres, camera space.
    cap_r : ndarray of shape (C,), float64
        Capsule radii, metres.
    cap_part : ndarray of shape (C,), int64
        Body part of each capsule.
    ell_c : ndarray of shape (E, 3), float64
        Ellipsoid centres.
    ell_R : ndarray of shape (E, 3, 3), float64
        Rows are the ellipsoid's unit axes in camera space.
    ell_s : ndarray of shape (E, 3), float64
        Semi-axis lengths along those rows, metres.
    ell_part : ndarray of shape (E,), int64
    rx : ndarray of shape (W,), float64
        x of each column's ray at z = 1.
    ry : ndarray of shape (H,), float64
        y of each row's ray at z = 1.
    fx, fy, cx, cy : float
        Intrinsics (for the bounding boxes).

    Returns
    -------
    depth : ndarray of shape (H, W), float32
        Depth of the nearest hit, 0 where nothing is hit.
    part : ndarray of shape (H, W), int8
        Body part of the nearest hit, -1 where nothing is hit.
    cos_incidence : ndarray of shape (H, W), float32
        Cosine between the reversed ray and the surface normal at the hit.
    """
    W = rx.shape[0]
    H = ry.shape[0]
    depth = np.full((H, W), np.inf)
    part = np.full((H, W), -1, dtype=np.int8)
    cosi = np.zeros((H, W), dtype=np.float32)
    lo = np.empty(3)
    hi = np.empty(3)
    for c in range(cap_a.shape[0]):
        a = cap_a[c]
        b = cap_b[c]
        r = cap_r[c]
        for k in range(3):
            lo[k] = min(a[k], b[k]) - r
            hi[k] = max(a[k], b[k]) + r
        u0, u1, v0, v1 = _bbox(lo, hi, fx, fy, cx, cy, W, H)
        bax, bay, baz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
        baba = bax * bax + bay * bay + baz * baz
        # ray origin is 0, so oa = -a
        oax, oay, oaz = -a[0], -a[1], -a[2]
        baoa = bax * oax + bay * oay + baz * oaz
        oaoa = oax * oax + oay * oay + oaz * oaz
        obx, oby, obz = -b[0], -b[1], -b[2]
        obob = obx * obx + oby * oby + obz * obz
        rr = r * r
        for v in range(v0, v1):
            dy0 = ry[v]
            for u in range(u0, u1):
                dx0 = rx[u]
                inv = 1.0 / math.sqrt(dx0 * dx0 + dy0 * dy0 + 1.0)
                dx, dy, dz = dx0 * inv, dy0 * inv, inv
                bard = bax * dx + bay * dy + baz * dz
                rdoa = dx * oax + dy * oay + dz * oaz
                A = baba - bard * bard
                B = baba * rdoa - baoa * bard
                Cc = baba * oaoa - baoa * baoa - rr * baba
                t = -1.0
                nx, ny, nz = 0.0, 0.0, 0.0
                h = B * B - A * Cc
                if h >= 0.0 and A > 1e-12:
                    tc = (-B - math.sqrt(h)) / A
                    y = baoa + tc * bard
                    if y > 0.0 and y < baba:
                        t = tc
                        s = y / baba
                        nx = (oax + t * dx - bax * s) / r
                        ny = (oay + t * dy - bay * s) / r
                        nz = (oaz + t * dz - baz * s) / r
                    else:
                        # the end cap sphere on the side where the infinite cylinder was hit
                        if y <= 0.0:
                            ocx, ocy, ocz, ococ = oax, oay, oaz, oaoa
                        else:
                            ocx, ocy, ocz, ococ = obx, oby, obz, obob
                        t, nx, ny, nz = _cap_hit(dx, dy, dz, ocx, ocy, ocz, ococ, rr, r)
                elif A <= 1e-12:
                    # ray parallel to the axis: only the nearer cap can be hit
                    best = 1e30
                    for side in range(2):
                        if side == 0:
                            ocx, ocy, ocz, ococ = oax, oay, oaz, oaoa
                        else:
                            ocx, ocy, ocz, ococ = obx, oby, obz, obob
                        ts, hx, hy, hz = _cap_hit(dx, dy, dz, ocx, ocy, ocz, ococ, rr, r)
                        if 0.0 < ts < best:
                            best = ts
                            nx, ny, nz = hx, hy, hz
                    if best < 1e30:
                        t = best
                if t > 0.0:
                    z = t * dz
                    if z < depth[v, u]:
                        depth[v, u] = z
                        part[v, u] = cap_part[c]
                        cosi[v, u] = -(nx * dx + ny * dy + nz * dz)
    for e in range(ell_c.shape[0]):
        cen = ell_c[e]
        R = ell_R[e]
        sa = ell_s[e]
        for k in range(3):
            ext = 0.0
            for m in range(3):
                ext += (R[m, k] * sa[m]) ** 2
            ext = math.sqrt(ext)
            lo[k] = cen[k] - ext
            hi[k] = cen[k] + ext
        u0, u1, v0, v1 = _bbox(lo, hi, fx, fy, cx, cy, W, H)
        # origin in the unit-sphere frame: o' = R (0 - c) / s
        o0 = -(R[0, 0] * cen[0] + R[0, 1] * cen[1] + R[0, 2] * cen[2]) / sa[0]
        o1 = -(R[1, 0] * cen[0] + R[1, 1] * cen[1] + R[1, 2] * cen[2]) / sa[1]
        o2 = -(R[2, 0] * cen[0] + R[2, 1] * cen[1] + R[2, 2] * cen[2]) / sa[2]
        Cc = o0 * o0 + o1 * o1 + o2 * o2 - 1.0
        for v in range(v0, v1):
            dy = ry[v]
            for u in range(u0, u1):
                dx = rx[u]
                d0 = (R[0, 0] * dx + R[0, 1] * dy + R[0, 2]) / sa[0]
                d1 = (R[1, 0] * dx + R[1, 1] * dy + R[1, 2]) / sa[1]
                d2 = (R[2, 0] * dx + R[2, 1] * dy + R[2, 2]) / sa[2]
                A = d0 * d0 + d1 * d1 + d2 * d2
                B = o0 * d0 + o1 * d1 + o2 * d2
                h = B * B - A * Cc
                if h < 0.0:
                    continue
                t = (-B - math.sqrt(h)) / A
                if t <= 0.0 or t >= depth[v, u]:
                    continue
                # gradient of the implicit function: R^T (q / s)
                q0 = (o0 + t * d0) / sa[0]
                q1 = (o1 + t * d1) / sa[1]
                q2 = (o2 + t * d2) / sa[2]
                nx = R[0, 0] * q0 + R[1, 0] * q1 + R[2, 0] * q2
                ny = R[0, 1] * q0 + R[1, 1] * q1 + R[2, 1] * q2
                nz = R[0, 2] * q0 + R[1, 2] * q1 + R[2, 2] * q2
                nn = math.sqrt(nx * nx + ny * ny + nz * nz)
                dn = math.sqrt(dx * dx + dy * dy + 1.0)
                depth[v, u] = t  # unnormalised ray: t is the depth
                part[v, u] = ell_part[e]
                cosi[v, u] = -(nx * dx + ny * dy + nz) / (nn * dn)
    out = np.zeros((H, W), dtype=np.float32)
    for v in range(H):
        for u in range(W):
            if depth[v, u] < 1e30:
                out[v, u] = depth[v, u]
    return out, part, cosi
