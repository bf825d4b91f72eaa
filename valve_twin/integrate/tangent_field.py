"""The augmented vector field of a state and its deviation vectors, and its exact Jacobian.

Pure module (numpy + numba's register_jitable; compiled by `tangent_flow`). For a system
y' = f(t, y) (`tangent_system`) and k deviation vectors w_j::

    z = (y, w_1, ..., w_k, s),    z' = (f(t, y), J w_1, ..., J w_k, tr J)

s = int tr J dt is ln det of the tangent map (Liouville). RODAS4 needs the exact Jacobian
of what it integrates (a Rosenbrock method loses its order with an approximate one);
its lower blocks d(J w_j)/dy and d(tr J)/dy hold second derivatives of f, taken by
central differences of the analytic Jacobian, one-sided where a difference would reach
into another region of a piecewise f (the kink at a stop never enters).

Unlike f, the tangent field J w jumps at a switch of a piecewise f (the contact
stiffness enters J). A step integrates one piece (the region of its Jacobian point), but
a stage point may lie a sliver beyond it: where the driver starts a step a rounding
sliver short of a switch with the Jacobian of the piece beyond, or where a step ends just
past the switch it was shortened to. There the tangent field uses the piece's Jacobian
at the boundary point (`_jacobian_of_piece`), so no step integrates w across the jump.

args = make_args(...): (functions, params, n, k, eps, work arrays).
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

FD_STEP = 1e-6
"""Relative step (of each component's scale) of the differences of the Jacobian."""


@register_jitable
def _unpack(z, n, y):
    for i in range(n):
        y[i] = z[i]


BOUNDARY_BISECTIONS = 40


@register_jitable
def _jacobian_of_piece(t, y, args, jm):
    """J of the step's piece at a stage point y that lies a sliver beyond its boundary.

    The boundary point on the segment from the step's Jacobian point (inside the piece)
    to y is found by bisection; J there, from inside, continues the piece's J to O(sliver).
    """
    fns, p, r_step, y_in, yb = args[0], args[1], args[13][0], args[14], args[15]
    lo, hi = 0.0, 1.0
    for _ in range(BOUNDARY_BISECTIONS):
        mid = 0.5 * (lo + hi)
        for i in range(y.size):
            yb[i] = y_in[i] + mid * (y[i] - y_in[i])
        if fns[3](yb, p) == r_step:
            lo = mid
        else:
            hi = mid
    for i in range(y.size):
        yb[i] = y_in[i] + lo * (y[i] - y_in[i])
    fns[1](t, yb, p, jm)


@register_jitable
def tangent_rhs(t, z, args, out):
    fns, p, n, k, y, fy, jm = args[0], args[1], args[2], args[3], args[5], args[6], args[7]
    _unpack(z, n, y)
    fns[0](t, y, p, fy)
    r_step = args[13][0]
    if r_step < 0 or fns[3](y, p) == r_step:      # (no step yet: the initial guess)
        fns[1](t, y, p, jm)
    else:
        _jacobian_of_piece(t, y, args, jm)
    for i in range(n):
        out[i] = fy[i]
    tr = 0.0
    for i in range(n):
        tr += jm[i, i]
    for j in range(k):
        base = n + j * n
        for i in range(n):
            acc = 0.0
            for m in range(n):
                acc += jm[i, m] * z[base + m]
            out[base + i] = acc
    out[n + k * n] = tr


@register_jitable
def _jacobian_beside(t, y, m, step, r0, fns, p, yd, jm, out):
    """J at y + step e_m into out if that point lies in region r0 (returns |step|);
    otherwise J(y) = jm (returns 0: the difference becomes one-sided)."""
    yd[:] = y
    yd[m] = y[m] + step
    if fns[3](yd, p) == r0:
        fns[1](t, yd, p, out)
        return abs(step)
    out[:, :] = jm
    return 0.0


@register_jitable
def tangent_jac(t, z, args, out):
    fns, p, n, k, eps, y, jm, jp, jn, yd = args[0], args[1], args[2], args[3], args[4], \
        args[5], args[8], args[9], args[10], args[11]
    _unpack(z, n, y)
    fns[1](t, y, p, jm)
    r0 = fns[3](y, p)
    args[13][0] = r0                     # the step's piece, for tangent_rhs
    args[14][:] = y
    big = out.shape[0]
    for i in range(big):
        for j in range(big):
            out[i, j] = 0.0
    for b in range(k + 1):
        for i in range(n):
            for j in range(n):
                out[b * n + i, b * n + j] = jm[i, j]
    for m in range(n):                   # d/dy_m of (J w_j) and of tr J
        h_plus = _jacobian_beside(t, y, m, eps[m], r0, fns, p, yd, jm, jp)
        h_minus = _jacobian_beside(t, y, m, -eps[m], r0, fns, p, yd, jm, jn)
        width = h_plus + h_minus
        if width == 0.0:
            continue
        inv = 1.0 / width
        dtr = 0.0
        for i in range(n):
            dtr += (jp[i, i] - jn[i, i]) * inv
        out[n + k * n, m] = dtr
        for j in range(k):
            base = n + j * n
            for i in range(n):
                acc = 0.0
                for q in range(n):
                    acc += (jp[i, q] - jn[i, q]) * z[base + q]
                out[base + i, m] = acc * inv


@register_jitable
def tangent_dfdt(t, z, args, out):
    """Explicit time derivative: f_t for y; J is taken as not depending on t explicitly."""
    fns, p, n, y, fy = args[0], args[1], args[2], args[5], args[6]
    _unpack(z, n, y)
    fns[2](t, y, p, fy)
    for i in range(out.size):
        out[i] = 0.0
    for i in range(n):
        out[i] = fy[i]


@register_jitable
def tangent_region(z, args):
    fns, p, n, yr = args[0], args[1], args[2], args[12]
    _unpack(z, n, yr)
    return fns[3](yr, p)


@register_jitable
def tangent_gap(z, args, r):
    """The driver's gap from the region alone (+1 inside r, -1 beyond): a system's stop
    crossings are then located by bisection."""
    return 1.0 if tangent_region(z, args) == r else -1.0


@register_jitable
def make_args(fns, p, n, k, eps):
    return (fns, p, n, k, eps, np.empty(n), np.empty(n), np.empty((n, n)), np.empty((n, n)),
            np.empty((n, n)), np.empty((n, n)), np.empty(n), np.empty(n),
            np.full(1, -1, dtype=np.int64), np.zeros(n), np.zeros(n))
