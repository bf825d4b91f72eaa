"""RODAS4: a 6-stage, order-4(3), L-stable and stiffly accurate Rosenbrock method.

Pure module (numpy + numba's register_jitable). One step over [t, t + h]; the stepper
never chooses h, loops, logs or reads a clock (controller and driver do that).

Why this method: the valve's penalty contact is a lightly damped ~0.6 MHz mode. An
L-stable method damps such modes at any step size instead of following them, and a
stiffly accurate one (the last stage is the solution) keeps that damping exact for the
stiff components. Rosenbrock methods need one LU of (I/(h gamma) - J) per step and no
Newton iteration, which is the cheapest implicit step for a 3-state system with an
exact Jacobian.

Stages, in Hairer & Wanner's transformed variables u_i (Solving ODEs II, Sec. IV.7)::

    (I / (h gamma) - J) u_i = f(t + c_i h, y + sum_j a_ij u_j) + sum_j (C_ij / h) u_j
                              + h d_i df/dt
    y1 = y + a_5j u_j + u_5 + u_6,   error estimate u_6

Dense output (order 3): y(theta) = (1 - theta) y0 + theta (y1 + (1 - theta)(K1 + theta K2)),
with K1, K2 fixed combinations of u_1..u_5.

Coefficients: Hairer & Wanner's RODAS (gamma = 1/4), as published with their code.
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

from valve_twin.integrate.linalg import lu_factor, lu_solve

ORDER = 4              # order of the solution; the embedded estimate has order 3
GAMMA = 0.25
A21 = 1.544
A31, A32 = 0.9466785280815826, 0.2557011698983284
A41, A42, A43 = 3.314825187068521, 2.896124015972201, 0.9986419139977817
A51, A52, A53, A54 = 1.221224509226641, 6.019134481288629, 12.53708332932087, \
    -0.6878860361058950
C21 = -5.6688
C31, C32 = -2.430093356833875, -0.2063599157091915
C41, C42, C43 = -0.1073529058151375, -9.594562251023355, -20.47028614809616
C51, C52, C53, C54 = 7.496443313967647, -10.24680431464352, -33.99990352819905, \
    11.70890893206160
C61, C62, C63, C64, C65 = 8.083246795921522, -7.981132988064893, -31.52159432874371, \
    16.31930543123136, -6.058818238834054
CT2, CT3, CT4 = 0.386, 0.21, 0.63            # stage times c_i (c_5 = c_6 = 1)
D1, D2, D3, D4 = 0.25, -0.1043, 0.1035, -0.0362   # gamma_i: weights of df/dt
H21, H22, H23, H24, H25 = 10.12623508344586, -7.487995877610167, -34.80091861555747, \
    -7.992771707568823, 1.025137723295662
H31, H32, H33, H34, H35 = -0.6762803392801253, 6.087714651680015, 16.43084320892478, \
    24.76722511418386, -6.594389125716872
N_FEV_PER_STEP = 6


@register_jitable
def _stage_state(y, k, coeffs, count, out):
    for i in range(y.size):
        s = y[i]
        for j in range(count):
            s += coeffs[j] * k[j, i]
        out[i] = s


@register_jitable
def _stage_rhs(k, coeffs, count, inv_h, f, ft, hd, out):
    for i in range(f.size):
        s = f[i] + hd * ft[i]
        for j in range(count):
            s += coeffs[j] * inv_h * k[j, i]
        out[i] = s


@register_jitable
def rodas4_step(rhs, jac, dfdt, args, t, y, yj, h, rtol, atol, y1, dense, ws):
    """One RODAS4 step from (t, y) with step h; the Jacobian is evaluated at yj.

    yj is y except right after a switch of a piecewise RHS, where the driver passes a
    state just past the switch so that the step uses the Jacobian of the piece it
    integrates.

    Writes the new state into y1 and the dense-output coefficients (K1, K2) into the rows
    of dense (shape (2, n)); `ws` is a workspace from `workspace(n)`. Returns the RMS
    error norm of the embedded estimate, scaled by atol + rtol max(|y|, |y1|), or inf
    when the step produced a non-finite value or a singular iteration matrix.
    """
    k, mat, piv, ytmp, f, ft, b, coef = ws
    n = y.size
    jac(t, yj, args, mat)
    dfdt(t, y, args, ft)
    inv_hg = 1.0 / (h * GAMMA)
    for i in range(n):
        for j in range(n):
            mat[i, j] = -mat[i, j]
        mat[i, i] += inv_hg
    if not lu_factor(mat, piv):
        return np.inf
    inv_h = 1.0 / h
    # stage 1
    rhs(t, y, args, f)
    _stage_rhs(k, coef, 0, inv_h, f, ft, h * D1, b)
    lu_solve(mat, piv, b)
    k[0, :] = b
    # stage 2
    coef[0] = A21
    _stage_state(y, k, coef, 1, ytmp)
    rhs(t + CT2 * h, ytmp, args, f)
    coef[0] = C21
    _stage_rhs(k, coef, 1, inv_h, f, ft, h * D2, b)
    lu_solve(mat, piv, b)
    k[1, :] = b
    # stage 3
    coef[0], coef[1] = A31, A32
    _stage_state(y, k, coef, 2, ytmp)
    rhs(t + CT3 * h, ytmp, args, f)
    coef[0], coef[1] = C31, C32
    _stage_rhs(k, coef, 2, inv_h, f, ft, h * D3, b)
    lu_solve(mat, piv, b)
    k[2, :] = b
    # stage 4
    coef[0], coef[1], coef[2] = A41, A42, A43
    _stage_state(y, k, coef, 3, ytmp)
    rhs(t + CT4 * h, ytmp, args, f)
    coef[0], coef[1], coef[2] = C41, C42, C43
    _stage_rhs(k, coef, 3, inv_h, f, ft, h * D4, b)
    lu_solve(mat, piv, b)
    k[3, :] = b
    # stage 5 (its state is the embedded order-3 solution)
    coef[0], coef[1], coef[2], coef[3] = A51, A52, A53, A54
    _stage_state(y, k, coef, 4, ytmp)
    rhs(t + h, ytmp, args, f)
    coef[0], coef[1], coef[2], coef[3] = C51, C52, C53, C54
    _stage_rhs(k, coef, 4, inv_h, f, ft, 0.0, b)
    lu_solve(mat, piv, b)
    k[4, :] = b
    # stage 6 (stiffly accurate: y + ... + u5 is the stage-6 state)
    for i in range(n):
        ytmp[i] += k[4, i]
    rhs(t + h, ytmp, args, f)
    coef[0], coef[1], coef[2], coef[3], coef[4] = C61, C62, C63, C64, C65
    _stage_rhs(k, coef, 5, inv_h, f, ft, 0.0, b)
    lu_solve(mat, piv, b)
    k[5, :] = b
    err = 0.0
    for i in range(n):
        y1[i] = ytmp[i] + k[5, i]
        scale = atol[i] + rtol * max(abs(y[i]), abs(y1[i]))
        err += (k[5, i] / scale) ** 2
        dense[0, i] = H21 * k[0, i] + H22 * k[1, i] + H23 * k[2, i] + H24 * k[3, i] \
            + H25 * k[4, i]
        dense[1, i] = H31 * k[0, i] + H32 * k[1, i] + H33 * k[2, i] + H34 * k[3, i] \
            + H35 * k[4, i]
    err = np.sqrt(err / n)
    if not np.isfinite(err):
        return np.inf
    return err


@register_jitable
def dense_eval(y0, y1, dense, theta, out):
    """State at t0 + theta h from the last step's dense output (0 <= theta <= 1)."""
    th1 = 1.0 - theta
    for i in range(y0.size):
        out[i] = th1 * y0[i] + theta * (y1[i] + th1 * (dense[0, i] + theta * dense[1, i]))


@register_jitable
def workspace(n):
    """Work arrays of one stepper: stages, matrix, pivots and vectors for dimension n."""
    return (np.zeros((6, n)), np.zeros((n, n)), np.zeros(n, dtype=np.int64), np.zeros(n),
            np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(6))
