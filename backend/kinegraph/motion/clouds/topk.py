"""Insertion into a sorted top-k inside numba kernels: the k nearest nodes of deformation blending
(``deform_graph``) and the k best exemplars of the coarse search (``exemplar_index``)."""

from __future__ import annotations

import numba


@numba.njit(cache=True, nogil=True, inline="always")
def topk_insert(vals, idx, v, s):
    """Insert (v, s) into the ascending top-k arrays ``vals``/``idx`` if it belongs there."""
    k = vals.shape[0]
    if not v < vals[k - 1]:
        return
    m = k - 1
    while m > 0 and vals[m - 1] > v:
        vals[m] = vals[m - 1]
        idx[m] = idx[m - 1]
        m -= 1
    vals[m] = v
    idx[m] = s
