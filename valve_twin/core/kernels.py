"""Right-hand side and analytic Jacobian of the valve ODE, as branch-free array maths.

Pure module (numpy + numba's `register_jitable`, no compilation at import). Every function
takes scalars or broadcastable numpy arrays when called from Python, and is compiled
inline when called from a numba `@njit` function (see `valve_twin.core.compiled`).

State (x, v, p): poppet lift [m], lift velocity [m/s], upstream gauge pressure [Pa];
input q: commanded flow rate [m^3/s]; `pv`: packed parameter vector (`valve_twin.core.model.pack`).

Equations (paper Eqs. 2A-1 to 2A-8, with the documented choices of docs/model.md)::

    x' = v
    v' = (-c v - k x + A_p p + F_m + F_i - F_0) / m
    p' = (q - Q_v - Q_b) / (beta V)
    Q_v = C_d,v S h u,  Q_b = C_d,b A_b u,  h = max(x - x_1, 0),  u = u_r(p) (signed root)
    F_m = 2 C_f (C_d,v S h)^2 p / A_p
    F_i = -k_i (min(x - x_1, 0) + max(x - x_2, 0))
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

# Layout of the packed parameter vector (see model.pack).
P_MASS, P_K, P_KI, P_C, P_F0, P_AP, P_AB, P_CDV, P_CDB, P_CF = range(10)
P_RHO, P_BETA_V, P_NU, P_X1, P_X2, P_S, P_LAW, P_LCRIT, P_PREG, P_DHB = range(10, 20)
# derived entries (precomputed so that the compiled kernels multiply instead of divide)
P_UREG, P_INV_RHO, P_INV_PREG, P_INV_MASS, P_INV_BETA_V, P_GAIN_FM = range(20, 26)
N_PACKED = 26

# The smooth pieces of the RHS (the stops switch the contact force and the opening).
PIECE_SEAT, PIECE_FREE, PIECE_UPPER = 0, 1, 2


@register_jitable(inline='always')
def orifice_velocity(p, pv):
    """Signed orifice velocity u = sign(p) sqrt(2|p|/rho) [m/s] and du/dp [m/(s Pa)].

    Below |p| = p_r the root is replaced by the odd cubic u_r (5 s - s^3) / 4, s = p / p_r,
    u_r = sqrt(2 p_r / rho), which matches value and slope at |p| = p_r (C1) and keeps
    du/dp finite at p = 0. Above p_r the root is exact.
    """
    p_r = pv[P_PREG]
    a = np.abs(p)
    exact = 1.0 * (a >= p_r)
    a_safe = np.maximum(a, p_r)
    root = np.sqrt(2.0 * a_safe * pv[P_INV_RHO])
    s = np.minimum(np.maximum(p * pv[P_INV_PREG], -1.0), 1.0)
    u_r = pv[P_UREG]
    u_cubic = 0.25 * u_r * (5.0 - s * s) * s
    du_cubic = 0.25 * u_r * (5.0 - 3.0 * s * s) * pv[P_INV_PREG]
    u = exact * (np.sign(p) * root) + (1.0 - exact) * u_cubic
    du = exact * (0.5 * root / a_safe) + (1.0 - exact) * du_cubic
    return u, du


@register_jitable(inline='always')
def discharge_coefficient(c_max, d_h, d_dh_dx, u, du_dp, p, pv):
    """Discharge coefficient C_d and its partials (dC/dx, dC/dp) for hydraulic diameter d_h [m].

    law 0 (constant): C_d = C_d,max. law 1 (tanh): C_d = C_d,max tanh(2 lambda / lambda_crit)
    with the flow number lambda = (d_h / nu) |u|.
    """
    law = pv[P_LAW]
    if law == 0.0:
        return c_max, 0.0, 0.0
    lam_scale = 2.0 / (pv[P_NU] * pv[P_LCRIT])
    th = np.tanh(lam_scale * d_h * np.abs(u))
    slope = c_max * (1.0 - th * th) * lam_scale
    c_tanh = c_max * th
    dc_dx = law * slope * d_dh_dx * np.abs(u)
    dc_dp = law * slope * d_h * np.sign(p) * du_dp
    return (1.0 - law) * c_max + law * c_tanh, dc_dx, dc_dp


@register_jitable(inline='always')
def fluid_terms(x, p, pv):
    """Valve flow Q_v, bleed flow Q_b [m^3/s], momentum force F_m [N] and their partials.

    Returns (q_v, q_b, f_m, dqv_dx, dqv_dp, dqb_dp, dfm_dx, dfm_dp).
    """
    opening = x - pv[P_X1]
    return fluid_terms_at_opening(np.maximum(opening, 0.0), 1.0 * (opening > 0.0), p, pv)


@register_jitable(inline='always')
def fluid_terms_at_opening(h, is_open, p, pv):
    """`fluid_terms` for an opening h [m] with slope dh/dx = is_open (0 or 1)."""
    u, du = orifice_velocity(p, pv)
    s = pv[P_S]
    cv, dcv_dx, dcv_dp = discharge_coefficient(pv[P_CDV], 2.0 * h, 2.0 * is_open, u, du, p, pv)
    cb, _, dcb_dp = discharge_coefficient(pv[P_CDB], pv[P_DHB], 0.0, u, du, p, pv)
    area_v = cv * s * h                       # effective opening C_d,v A_v [m^2]
    darea_dx = s * (cv * is_open + h * dcv_dx)
    darea_dp = s * h * dcv_dp
    q_v = area_v * u
    q_b = cb * pv[P_AB] * u
    dqv_dx = darea_dx * u
    dqv_dp = darea_dp * u + area_v * du
    dqb_dp = pv[P_AB] * (dcb_dp * u + cb * du)
    gain = pv[P_GAIN_FM]
    f_m = gain * area_v * area_v * p
    dfm_dx = gain * 2.0 * area_v * darea_dx * p
    dfm_dp = gain * (area_v * area_v + 2.0 * area_v * darea_dp * p)
    return q_v, q_b, f_m, dqv_dx, dqv_dp, dqb_dp, dfm_dx, dfm_dp


@register_jitable(inline='always')
def impact_force(x, pv):
    """Penalty force of the stops F_i [N] (Eq. 2A-5) and its slope dF_i/dx [N/m]."""
    below = np.minimum(x - pv[P_X1], 0.0)
    above = np.maximum(x - pv[P_X2], 0.0)
    in_contact = 1.0 * (x <= pv[P_X1]) + 1.0 * (x >= pv[P_X2])
    return -pv[P_KI] * (below + above), -pv[P_KI] * in_contact


@register_jitable(inline='always')
def force_sum(x, v, p, f_m, f_i, pv):
    """Sum of the forces on the poppet [N], -c v - k x + A_p p + F_m + F_i - F_0, given the
    momentum force F_m and the impact force F_i [N]."""
    return -pv[P_C] * v - pv[P_K] * x + pv[P_AP] * p + f_m + f_i - pv[P_F0]


@register_jitable(inline='always')
def net_force(x, v, p, pv):
    """Sum of the forces on the poppet [N]: -c v - k x + A_p p + F_m + F_i - F_0."""
    return force_sum(x, v, p, fluid_terms(x, p, pv)[2], impact_force(x, pv)[0], pv)


@register_jitable(inline='always')
def derivatives(x, v, p, q, pv):
    """Time derivatives (x', v', p') in (m/s, m/s^2, Pa/s)."""
    q_v, q_b, f_m, _, _, _, _, _ = fluid_terms(x, p, pv)
    force = force_sum(x, v, p, f_m, impact_force(x, pv)[0], pv)
    return v + 0.0 * x, force * pv[P_INV_MASS], (q - q_v - q_b) * pv[P_INV_BETA_V]


@register_jitable(inline='always')
def piece_of(x, pv):
    """The smooth piece of the RHS that lift x [m] lies in: PIECE_SEAT (x <= x_1),
    PIECE_UPPER (x >= x_2) or PIECE_FREE, the comparisons the kernels switch on.
    Scalars only (it branches), as does `derivatives_on`."""
    if x <= pv[P_X1]:
        return PIECE_SEAT
    if x >= pv[P_X2]:
        return PIECE_UPPER
    return PIECE_FREE


@register_jitable(inline='always')
def derivatives_on(x, v, p, q, pv, piece):
    """`derivatives` of one smooth piece, continued past its bounds.

    Equal to `derivatives` wherever `piece_of(x) == piece`. Beyond, the piece's own
    formulas go on: on the seat the valve stays closed (h = 0) and F_i = -k_i (x - x_1);
    in flight F_i = 0 and h = x - x_1; on the upper stop F_i = -k_i (x - x_2). A step
    that integrates one piece then sees a smooth RHS even where its stage states stray
    across a stop, and the switch is located on its dense output instead.
    """
    opening = x - pv[P_X1]
    if piece == PIECE_SEAT:
        q_v, q_b, f_m = fluid_terms_at_opening(0.0, 0.0, p, pv)[:3]
        f_i = -pv[P_KI] * opening
    else:
        q_v, q_b, f_m = fluid_terms_at_opening(opening, 1.0, p, pv)[:3]
        f_i = -pv[P_KI] * (x - pv[P_X2]) if piece == PIECE_UPPER else 0.0
    return v, force_sum(x, v, p, f_m, f_i, pv) * pv[P_INV_MASS], (q - q_v - q_b) * pv[P_INV_BETA_V]


@register_jitable(inline='always')
def jacobian_entries(x, v, p, pv):
    """Non-constant Jacobian entries (J10, J11, J12, J20, J22); J01 = 1, the rest are 0."""
    _, _, _, dqv_dx, dqv_dp, dqb_dp, dfm_dx, dfm_dp = fluid_terms(x, p, pv)
    dfi_dx = impact_force(x, pv)[1]
    inv_m = pv[P_INV_MASS]
    j10 = (-pv[P_K] + dfm_dx + dfi_dx) * inv_m
    j11 = -pv[P_C] * inv_m + 0.0 * v
    j12 = (pv[P_AP] + dfm_dp) * inv_m
    j20 = -dqv_dx * pv[P_INV_BETA_V]
    j22 = -(dqv_dp + dqb_dp) * pv[P_INV_BETA_V]
    return j10, j11, j12, j20, j22
