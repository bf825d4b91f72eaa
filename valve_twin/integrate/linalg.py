"""Small dense LU factorisation with partial pivoting, for the implicit stages.

Pure module (numpy + numba's register_jitable): plain loops that numba compiles inline,
with an unrolled path for 3x3 systems (the valve), 4x faster than the loops there
(70 against 290 ns for a factorisation and six solves).
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable


@register_jitable(inline='always')
def lu_factor(a, piv):
    """Factor the square matrix a in place (L unit-lower, U upper); pivots into piv.

    The diagonal holds the reciprocals 1/u_ii, so that solves multiply instead of
    divide (three dependent divisions per 3x3 solve were its main cost). Returns False
    if a is singular to working precision. Inlined into the caller; the loops of the
    general case stay in a separate function.
    """
    if a.shape[0] == 3:
        return _lu3_factor(a, piv)
    return _lu_factor_n(a, piv)


@register_jitable(inline='always')
def lu_solve(a, piv, b):
    """Solve A x = b in place in b, with a and piv from lu_factor."""
    if a.shape[0] == 3:
        _lu3_solve(a, piv, b)
    else:
        _lu_solve_n(a, piv, b)


@register_jitable
def _lu_factor_n(a, piv):
    n = a.shape[0]
    for k in range(n):
        p = k
        big = abs(a[k, k])
        for i in range(k + 1, n):
            if abs(a[i, k]) > big:
                big = abs(a[i, k])
                p = i
        piv[k] = p
        if big == 0.0 or not np.isfinite(big):
            return False
        if p != k:
            for j in range(n):
                tmp = a[k, j]
                a[k, j] = a[p, j]
                a[p, j] = tmp
        inv = 1.0 / a[k, k]
        for i in range(k + 1, n):
            a[i, k] *= inv
            lik = a[i, k]
            if lik != 0.0:
                for j in range(k + 1, n):
                    a[i, j] -= lik * a[k, j]
    for k in range(n):
        a[k, k] = 1.0 / a[k, k]
    return True


@register_jitable
def _lu_solve_n(a, piv, b):
    n = a.shape[0]
    for k in range(n):
        p = piv[k]
        if p != k:
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
    for i in range(1, n):
        s = b[i]
        for j in range(i):
            s -= a[i, j] * b[j]
        b[i] = s
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= a[i, j] * b[j]
        b[i] = s * a[i, i]


@register_jitable(inline='always')
def _swap_rows3(a, i, j):
    t0, t1, t2 = a[i, 0], a[i, 1], a[i, 2]
    a[i, 0], a[i, 1], a[i, 2] = a[j, 0], a[j, 1], a[j, 2]
    a[j, 0], a[j, 1], a[j, 2] = t0, t1, t2


@register_jitable(inline='always')
def _lu3_factor(a, piv):
    p = 0
    if abs(a[1, 0]) > abs(a[0, 0]):
        p = 1
    if abs(a[2, 0]) > abs(a[p, 0]):
        p = 2
    piv[0] = p
    if a[p, 0] == 0.0 or not np.isfinite(a[p, 0]):
        return False
    if p != 0:
        _swap_rows3(a, 0, p)
    inv = 1.0 / a[0, 0]
    l1 = a[1, 0] * inv
    l2 = a[2, 0] * inv
    a[1, 0] = l1
    a[2, 0] = l2
    a[1, 1] -= l1 * a[0, 1]
    a[1, 2] -= l1 * a[0, 2]
    a[2, 1] -= l2 * a[0, 1]
    a[2, 2] -= l2 * a[0, 2]
    p = 2 if abs(a[2, 1]) > abs(a[1, 1]) else 1
    piv[1] = p
    if a[p, 1] == 0.0 or not np.isfinite(a[p, 1]):
        return False
    if p != 1:
        _swap_rows3(a, 1, 2)
    l3 = a[2, 1] / a[1, 1]             # (a[1, 1] is replaced by its reciprocal below)
    a[2, 1] = l3
    a[2, 2] -= l3 * a[1, 2]
    piv[2] = 2
    if a[2, 2] == 0.0 or not np.isfinite(a[2, 2]):
        return False
    a[0, 0] = inv
    a[1, 1] = 1.0 / a[1, 1]
    a[2, 2] = 1.0 / a[2, 2]
    return True


@register_jitable(inline='always')
def _lu3_solve(a, piv, b):
    p = piv[0]
    if p != 0:
        tmp = b[0]
        b[0] = b[p]
        b[p] = tmp
    if piv[1] != 1:
        tmp = b[1]
        b[1] = b[2]
        b[2] = tmp
    b1 = b[1] - a[1, 0] * b[0]
    b2 = b[2] - a[2, 0] * b[0] - a[2, 1] * b1
    x2 = b2 * a[2, 2]
    x1 = (b1 - a[1, 2] * x2) * a[1, 1]
    b[0] = (b[0] - a[0, 1] * x1 - a[0, 2] * x2) * a[0, 0]
    b[1] = x1
    b[2] = x2
