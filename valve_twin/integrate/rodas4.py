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
with K1, K2 fixed combinations of u_1..u_5, stored as power coefficients (`dense.py`).

Coefficients: Hairer & Wanner's RODAS (gamma = 1/4), as published with their code.
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

from valve_twin.integrate.dense import CUT_NEVER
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
def rodas4_step(rhs, jac, dfdt, args, t, y, h, rtol, atol, y1, dense, ws):
    """One RODAS4 step from (t, y) with step h and the Jacobian at (t, y).

    Writes the new state into y1 and the power coefficients of the dense output into
    the rows of dense (shape (dense.N_ROWS, n), `dense.py`); `ws` is a workspace from
    `workspace(n)`. Returns (err, order, evaluations of f, LU factorisations, h, whether
    the step may end inside on its dense output): err is the RMS error norm of the
    embedded estimate, scaled by atol + rtol max(|y|, |y1|), or inf when the step
    produced a non-finite value or a singular iteration matrix. The last is False here:
    the dense output (order 3) is less accurate than y1 (order 4), so the driver redoes a
    step that crosses a switch instead of cutting it on its dense output.
    """
    k, mat, piv, ytmp, f, ft, b, _ = ws
    k1, k2, k3, k4, k5, k6 = k[0], k[1], k[2], k[3], k[4], k[5]
    n = y.size
    jac(t, y, args, mat)
    dfdt(t, y, args, ft)
    inv_hg = 1.0 / (h * GAMMA)
    for i in range(n):
        for j in range(n):
            mat[i, j] = -mat[i, j]
        mat[i, i] += inv_hg
    if not lu_factor(mat, piv):
        return np.inf, ORDER, 0, 1, h, CUT_NEVER
    inv_h = 1.0 / h
    c21, c31, c32 = C21 * inv_h, C31 * inv_h, C32 * inv_h
    c41, c42, c43 = C41 * inv_h, C42 * inv_h, C43 * inv_h
    c51, c52, c53, c54 = C51 * inv_h, C52 * inv_h, C53 * inv_h, C54 * inv_h
    c61, c62, c63 = C61 * inv_h, C62 * inv_h, C63 * inv_h
    c64, c65 = C64 * inv_h, C65 * inv_h
    hd1, hd2, hd3, hd4 = h * D1, h * D2, h * D3, h * D4

    rhs(t, y, args, f)
    for i in range(n):
        k1[i] = f[i] + hd1 * ft[i]
    lu_solve(mat, piv, k1)

    for i in range(n):
        ytmp[i] = y[i] + A21 * k1[i]
    rhs(t + CT2 * h, ytmp, args, f)
    for i in range(n):
        k2[i] = f[i] + hd2 * ft[i] + c21 * k1[i]
    lu_solve(mat, piv, k2)

    for i in range(n):
        ytmp[i] = y[i] + A31 * k1[i] + A32 * k2[i]
    rhs(t + CT3 * h, ytmp, args, f)
    for i in range(n):
        k3[i] = f[i] + hd3 * ft[i] + c31 * k1[i] + c32 * k2[i]
    lu_solve(mat, piv, k3)

    for i in range(n):
        ytmp[i] = y[i] + A41 * k1[i] + A42 * k2[i] + A43 * k3[i]
    rhs(t + CT4 * h, ytmp, args, f)
    for i in range(n):
        k4[i] = f[i] + hd4 * ft[i] + c41 * k1[i] + c42 * k2[i] + c43 * k3[i]
    lu_solve(mat, piv, k4)

    for i in range(n):                  # stage-5 state: the embedded order-3 solution
        ytmp[i] = y[i] + A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]
    rhs(t + h, ytmp, args, f)
    for i in range(n):
        k5[i] = f[i] + c51 * k1[i] + c52 * k2[i] + c53 * k3[i] + c54 * k4[i]
    lu_solve(mat, piv, k5)

    for i in range(n):                  # stiffly accurate: stage-6 state = y + ... + u5
        ytmp[i] += k5[i]
    rhs(t + h, ytmp, args, f)
    for i in range(n):
        k6[i] = f[i] + c61 * k1[i] + c62 * k2[i] + c63 * k3[i] + c64 * k4[i] + c65 * k5[i]
    lu_solve(mat, piv, k6)

    err = 0.0
    for i in range(n):
        y1[i] = ytmp[i] + k6[i]
        scale = atol[i] + rtol * max(abs(y[i]), abs(y1[i]))
        err += (k6[i] / scale) ** 2
        dk1 = H21 * k1[i] + H22 * k2[i] + H23 * k3[i] + H24 * k4[i] + H25 * k5[i]
        dk2 = H31 * k1[i] + H32 * k2[i] + H33 * k3[i] + H34 * k4[i] + H35 * k5[i]
        dense[0, i] = y1[i] - y[i] + dk1          # power coefficients (`dense.py`)
        dense[1, i] = dk2 - dk1
        dense[2, i] = -dk2
        for row in range(3, dense.shape[0]):
            dense[row, i] = 0.0
    err = np.sqrt(err / n)
    if not np.isfinite(err):
        err = np.inf
    return err, ORDER, N_FEV_PER_STEP, 1, h, CUT_NEVER


@register_jitable
def workspace(n):
    """Work arrays of one stepper: stages, matrix, pivots and vectors for dimension n."""
    return (np.zeros((6, n)), np.zeros((n, n)), np.zeros(n, dtype=np.int64), np.zeros(n),
            np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(6))
