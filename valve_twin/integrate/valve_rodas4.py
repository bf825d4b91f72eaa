"""RODAS4 specialised to the valve: the method of `rodas4.rodas4_step`, on scalars.

Pure module (numpy + numba's register_jitable). Same coefficients, stages, dense output
and error estimate as the generic stepper, with three differences:

- Speed. The three states, the six stages and the five non-constant Jacobian entries are
  scalars, and the stage systems (I / (h gamma) - J) u = r are solved in closed form for
  the valve's sparsity J = [[0, 1, 0], [j10, j11, j12], [j20, 0, j22]]. The generic
  stepper passes small arrays between compiled functions, and the reference counting
  of those arrays was two thirds of its cost (`docs/integrator.md` has the numbers).
  The closed form eliminates with the pivots g = 1 / (h gamma) > 0 and g - j22 > 0
  (j22 <= 0: the orifices only drain); where the valve is on a stop every term of the
  remaining pivot is positive, so it loses no digits however large k_i / m is.
- Error weights. The mixed scale atol + rtol max(|y|, |y1|), except for the velocity
  while the poppet is pinned on a stop. There the penalty contact is a linear oscillator
  of angular frequency w = sqrt(k_i / m) (0.15-0.6 MHz) whose ringing after an impact
  decays over milliseconds (damping ratio ~1e-3). Its lift amplitude is |v| / w, so a
  velocity error dv moves the lift by dv / w only, and the velocity is weighted in the
  energy norm of that mode: w times the lift scale, capped at a tenth of the pinned
  depth. That lets the L-stable stepper damp ringing far below the lift tolerance
  instead of resolving it at ~25 steps per period. "Pinned" is decided from the
  oscillator's energy at both ends of the step: the ringing amplitude must stay below
  a quarter of the quasi-static depth, so that it cannot lift the poppet off. The same
  weight, without the depth's cap, applies where the whole ringing on a stop (pinned or
  not) stays below half the lift scale (GRAZING): a poppet that rests on a stop with a
  net force near zero, or whose bounces have died down to well below the lift
  tolerance, grazes it in sub-nanometre bounces that the mixed scale resolved at ~10
  attempts each (T1_m0.0105_Q50: 3 400 of its 7 000 steps). Impacts and bounces whose
  amplitude the lift tolerance can see are still resolved at the mixed scale.
- One smooth piece per step. Every stage evaluates the RHS of the piece the start state
  lies in (`kernels.derivatives_on`: seat, flight or upper stop), continued past the
  stop where a stage state strays across it. The driver locates the switch on the dense
  output and redoes the step up to it. With the switching RHS, a step that approached a
  stop saw the contact force in its last stages, was rejected or polluted by it, and
  crept up to the switch in ever shorter steps (about half the attempts of the
  bouncing cells).

The signature is the generic stepper's, so that the driver takes either; rhs, jac, dfdt
and ws are not used (the valve's functions are called directly).
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

from valve_twin.core import kernels as kn
from valve_twin.core.flow_input import flow_at, flow_slope
from valve_twin.integrate.dense import CUT_NEVER
from valve_twin.integrate.rodas4 import (A21, A31, A32, A41, A42, A43, A51, A52, A53, A54,
                                         C21, C31, C32, C41, C42, C43, C51, C52, C53, C54,
                                         C61, C62, C63, C64, C65, CT2, CT3, CT4, D1, D2,
                                         D3, D4, GAMMA, H21, H22, H23, H24, H25, H31, H32,
                                         H33, H34, H35, N_FEV_PER_STEP, ORDER)

PINNED_AMPLITUDE = 0.25     # ringing amplitude / depth below which a contact is pinned
DEPTH_FRACTION = 0.1        # cap of the lift error the velocity weight allows, / depth
GRAZING = 0.5               # ringing amplitude / lift scale below which a contact grazes


@register_jitable(inline='always')
def contact_depth(x, acc, pv, inv_w2):
    """Quasi-static depth [m] of the contact's equilibrium inside the stop x is on (<= 0:
    the net force pulls the poppet off it; 0 between the stops).

    x [m], acc = dv/dt [m/s^2], inv_w2 = m / k_i [s^2]. On a stop the lift obeys
    acc = -w^2 (x - x_eq) (the spring k << k_i aside), so x_eq = x + acc / w^2.
    """
    if x >= pv[kn.P_X2]:
        return (x - pv[kn.P_X2]) + acc * inv_w2
    if x <= pv[kn.P_X1]:
        return (pv[kn.P_X1] - x) - acc * inv_w2
    return 0.0


@register_jitable(inline='always')
def ringing_amplitude2(x, v, acc, pv, inv_w2):
    """Squared amplitude [m^2] of the contact oscillator's ringing about its quasi-static
    equilibrium (`contact_depth`), (acc / w^2)^2 + (v / w)^2; inf between the stops.

    x [m], v [m/s], acc = dv/dt [m/s^2], inv_w2 = m / k_i [s^2].
    """
    if pv[kn.P_X1] < x < pv[kn.P_X2]:
        return np.inf
    return (acc * inv_w2) ** 2 + v * v * inv_w2


@register_jitable
def pinned_depth(x, v, acc, pv, inv_w2):
    """Quasi-static depth [m] of a contact whose ringing cannot lift off, else 0.

    x [m], v [m/s], acc = dv/dt [m/s^2], inv_w2 = m / k_i [s^2]; the ringing amplitude
    (`ringing_amplitude2`) must stay below PINNED_AMPLITUDE times the depth.
    """
    depth = contact_depth(x, acc, pv, inv_w2)
    if depth <= 0.0:
        return 0.0
    if ringing_amplitude2(x, v, acc, pv, inv_w2) >= (PINNED_AMPLITUDE * depth) ** 2:
        return 0.0
    return depth


@register_jitable
def velocity_in_energy_norm(x, v, acc, pv, rtol, atol):
    """Whether `error_norm` weights the velocity in the contact's energy norm at this end
    of a step: the contact is pinned or grazing there. x [m], v [m/s], acc = dv/dt."""
    inv_w2 = pv[kn.P_MASS] / pv[kn.P_KI]
    sx = atol[0] + rtol * abs(x)
    return (pinned_depth(x, v, acc, pv, inv_w2) > 0.0
            or ringing_amplitude2(x, v, acc, pv, inv_w2) < (GRAZING * sx) ** 2)


@register_jitable(inline='always')
def stage_matrix(h_gamma, j10, j11, j12, j20, j22):
    """Factors of g I - J, g = 1 / (h gamma), for `solve_stage`: (g, q, s, a0, a2, inv_d).

    Row 0 gives u0 = (r0 + u1) / g and row 2 u2 = (r2 + j20 u0) / (g - j22); row 1 then
    leaves d u1 = r1 + a0 r0 + a2 r2. inv_d is inf or nan when g I - J is singular.
    """
    g = 1.0 / h_gamma
    q = 1.0 / g
    s = 1.0 / (g - j22)
    a0 = (j10 + j12 * j20 * s) * q
    d = (g - j11) - a0
    inv_d = 1.0 / d if (d != 0.0 and np.isfinite(d) and np.isfinite(s)) else np.inf
    return g, q, s, a0, j12 * s, inv_d


@register_jitable
def error_norm(x, v, p, x1, v1, p1, ex, ev, ep, acc0, acc1, pv, rtol, atol):
    """RMS of the error estimate (ex, ev, ep) over the valve's scales (module docstring).

    acc0, acc1: v' at the start and at the last stage (about the end) of the step.
    """
    sx = atol[0] + rtol * max(abs(x), abs(x1))
    sv = atol[1] + rtol * max(abs(v), abs(v1))
    sp = atol[2] + rtol * max(abs(p), abs(p1))
    inv_w2 = pv[kn.P_MASS] / pv[kn.P_KI]
    depth = min(pinned_depth(x, v, acc0, pv, inv_w2), pinned_depth(x1, v1, acc1, pv, inv_w2))
    if depth > 0.0:
        sv = max(sv, min(sx, DEPTH_FRACTION * depth) / np.sqrt(inv_w2))
    elif max(ringing_amplitude2(x, v, acc0, pv, inv_w2),
             ringing_amplitude2(x1, v1, acc1, pv, inv_w2)) < (GRAZING * sx) ** 2:
        sv = max(sv, sx / np.sqrt(inv_w2))          # a grazing contact
    return np.sqrt(((ex / sx) ** 2 + (ev / sv) ** 2 + (ep / sp) ** 2) / 3.0)


@register_jitable(inline='always')
def finish_step(x, v, p, x1, v1, p1, ex, ev, ep, acc0, acc1, pv, rtol, atol, y1):
    """A step's error norm (`error_norm`) with its end state written into y1, or inf
    (y1 untouched) for a non-finite step. Shared by the valve's steppers."""
    err = error_norm(x, v, p, x1, v1, p1, ex, ev, ep, acc0, acc1, pv, rtol, atol)
    if not np.isfinite(err):
        return np.inf
    y1[0] = x1
    y1[1] = v1
    y1[2] = p1
    return err


@register_jitable(inline='always')
def solve_stage(g, q, s, a0, a2, inv_d, j20, r0, r1, r2):
    """(u0, u1, u2) solving (g I - J) u = r, with the factors of `stage_matrix`."""
    u1 = (r1 + a0 * r0 + a2 * r2) * inv_d
    u0 = (r0 + u1) * q
    return u0, u1, (r2 + j20 * u0) * s


@register_jitable
def rhs_at(t, x, v, p, spec, pv, piece):
    """(x', v', p') at t on the smooth piece `piece`. A call, not inlined: six inlined
    copies of the kernels took the first compilation from 19 s to 47 s for 4-7 % of speed."""
    return kn.derivatives_on(x, v, p, flow_at(t, spec), pv, piece)


@register_jitable(inline='always')
def _cubic(dense, i, dy, k1, k2):
    """Power coefficients (`dense.py`) of component i of RODAS4's dense output
    dy theta + theta (1 - theta)(K1 + theta K2): dy + K1, K2 - K1, -K2, 0."""
    dense[0, i] = dy + k1
    dense[1, i] = k2 - k1
    dense[2, i] = -k2
    for row in range(3, dense.shape[0]):
        dense[row, i] = 0.0


@register_jitable
def valve_rodas4_step(rhs, jac, dfdt, args, t, y, h, rtol, atol, y1, dense, ws):
    """One RODAS4 step of the valve from (t, y); see rodas4.rodas4_step for the contract."""
    pv, spec = args
    x, v, p = y[0], y[1], y[2]
    j10, j11, j12, j20, j22 = kn.jacobian_entries(x, v, p, pv)
    piece = kn.piece_of(x, pv)
    f0x, f0v, f0p = rhs_at(t, x, v, p, spec, pv, piece)
    err = valve_rodas4_on(t, x, v, p, h, rtol, atol, pv, spec, piece, f0x, f0v, f0p,
                          j10, j11, j12, j20, j22, y1, dense)
    return err, ORDER, N_FEV_PER_STEP, 1, h, CUT_NEVER


@register_jitable(inline='always')
def valve_rodas4_on(t, x, v, p, h, rtol, atol, pv, spec, piece, f0x, f0v, f0p,
                    j10, j11, j12, j20, j22, y1, dense):
    """One RODAS4 step of size h [s] from (t, (x, v, p)) on `piece` (every stage
    integrates it), given f and the Jacobian entries at the start: writes y1 and the
    dense rows (`dense.py`); returns the error norm, or inf (non-finite step or singular
    matrix)."""
    ft = flow_slope(t, spec) / pv[kn.P_BETA_V]          # d(p')/dt; x' and v' have none
    g, q, s, a0, a2, inv_d = stage_matrix(h * GAMMA, j10, j11, j12, j20, j22)
    if not np.isfinite(inv_d):
        return np.inf
    inv_h = 1.0 / h

    k1x, k1v, k1p = solve_stage(g, q, s, a0, a2, inv_d, j20, f0x, f0v, f0p + h * D1 * ft)

    fx, fv, fp = rhs_at(t + CT2 * h, x + A21 * k1x, v + A21 * k1v, p + A21 * k1p, spec, pv, piece)
    c1 = C21 * inv_h
    k2x, k2v, k2p = solve_stage(g, q, s, a0, a2, inv_d, j20, fx + c1 * k1x, fv + c1 * k1v,
                                fp + h * D2 * ft + c1 * k1p)

    fx, fv, fp = rhs_at(t + CT3 * h, x + A31 * k1x + A32 * k2x, v + A31 * k1v + A32 * k2v,
                        p + A31 * k1p + A32 * k2p, spec, pv, piece)
    c1, c2 = C31 * inv_h, C32 * inv_h
    k3x, k3v, k3p = solve_stage(g, q, s, a0, a2, inv_d, j20, fx + c1 * k1x + c2 * k2x,
                                fv + c1 * k1v + c2 * k2v, fp + h * D3 * ft + c1 * k1p + c2 * k2p)

    fx, fv, fp = rhs_at(t + CT4 * h, x + A41 * k1x + A42 * k2x + A43 * k3x,
                        v + A41 * k1v + A42 * k2v + A43 * k3v,
                        p + A41 * k1p + A42 * k2p + A43 * k3p, spec, pv, piece)
    c1, c2, c3 = C41 * inv_h, C42 * inv_h, C43 * inv_h
    k4x, k4v, k4p = solve_stage(g, q, s, a0, a2, inv_d, j20,
                                fx + c1 * k1x + c2 * k2x + c3 * k3x,
                                fv + c1 * k1v + c2 * k2v + c3 * k3v,
                                fp + h * D4 * ft + c1 * k1p + c2 * k2p + c3 * k3p)

    # stage-5 state: the embedded order-3 solution
    yx = x + A51 * k1x + A52 * k2x + A53 * k3x + A54 * k4x
    yv = v + A51 * k1v + A52 * k2v + A53 * k3v + A54 * k4v
    yp = p + A51 * k1p + A52 * k2p + A53 * k3p + A54 * k4p
    fx, fv, fp = rhs_at(t + h, yx, yv, yp, spec, pv, piece)
    c1, c2, c3, c4 = C51 * inv_h, C52 * inv_h, C53 * inv_h, C54 * inv_h
    k5x, k5v, k5p = solve_stage(g, q, s, a0, a2, inv_d, j20,
                                fx + c1 * k1x + c2 * k2x + c3 * k3x + c4 * k4x,
                                fv + c1 * k1v + c2 * k2v + c3 * k3v + c4 * k4v,
                                fp + c1 * k1p + c2 * k2p + c3 * k3p + c4 * k4p)

    # stiffly accurate: stage-6 state = stage-5 state + u5
    yx += k5x
    yv += k5v
    yp += k5p
    fx, fv, fp = rhs_at(t + h, yx, yv, yp, spec, pv, piece)
    c1, c2, c3, c4, c5 = C61 * inv_h, C62 * inv_h, C63 * inv_h, C64 * inv_h, C65 * inv_h
    k6x, k6v, k6p = solve_stage(g, q, s, a0, a2, inv_d, j20,
                                fx + c1 * k1x + c2 * k2x + c3 * k3x + c4 * k4x + c5 * k5x,
                                fv + c1 * k1v + c2 * k2v + c3 * k3v + c4 * k4v + c5 * k5v,
                                fp + c1 * k1p + c2 * k2p + c3 * k3p + c4 * k4p + c5 * k5p)
    x1, v1, p1 = yx + k6x, yv + k6v, yp + k6p

    err = finish_step(x, v, p, x1, v1, p1, k6x, k6v, k6p, f0v, fv, pv, rtol, atol, y1)
    if err == np.inf:
        return err
    _cubic(dense, 0, x1 - x, H21 * k1x + H22 * k2x + H23 * k3x + H24 * k4x + H25 * k5x,
           H31 * k1x + H32 * k2x + H33 * k3x + H34 * k4x + H35 * k5x)
    _cubic(dense, 1, v1 - v, H21 * k1v + H22 * k2v + H23 * k3v + H24 * k4v + H25 * k5v,
           H31 * k1v + H32 * k2v + H33 * k3v + H34 * k4v + H35 * k5v)
    _cubic(dense, 2, p1 - p, H21 * k1p + H22 * k2p + H23 * k3p + H24 * k4p + H25 * k5p,
           H31 * k1p + H32 * k2p + H33 * k3p + H34 * k4p + H35 * k5p)
    return err
