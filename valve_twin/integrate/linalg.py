"""Small dense LU factorisation with partial pivoting, for the implicit stages.

Pure module (numpy + numba's register_jitable): plain loops that numba compiles inline;
for the 3x3 valve system they beat a LAPACK call by avoiding its overhead.
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable


@register_jitable
def lu_factor(a, piv):
    """Factor the square matrix a in place (L unit-lower, U upper); pivots into piv.

    Returns False if a is singular to working precision.
    """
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
    return True


@register_jitable
def lu_solve(a, piv, b):
    """Solve A x = b in place in b, with a and piv from lu_factor."""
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
        b[i] = s / a[i, i]
