"""DOPRI5 on the valve's three scalars, on one smooth piece of its RHS.

Pure module (numpy + numba's register_jitable). The explicit method of `dopri5`, for the
parts of a trajectory where the valve is not stiff at the step size (`valve_stepper`
decides): free flight between the stops (the fastest mode there is the pressure's
relaxation, |lambda| <~ 1e5 1/s) and the short contacts of impacts that bounce, where
the 0.15-0.6 MHz contact oscillator is resolved anyway. Like `valve_rodas4`, every stage
evaluates the piece of the start state (`kernels.derivatives_on`), and the error is
measured with the same scales (`valve_rodas4.error_norm`).
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

from valve_twin.integrate.dopri5 import (A21, A31, A32, A41, A42, A43, A51, A52, A53, A54,
                                         A61, A62, A63, A64, A65, B1, B3, B4, B5, B6, C2,
                                         C3, C4, C5, DD1, DD3, DD4, DD5, DD6, DD7, E1, E3,
                                         E4, E5, E6, E7)
from valve_twin.integrate.valve_rodas4 import finish_step, rhs_at


@register_jitable(inline='always')
def _quartic(dense, i, dy, hf0, hf1, d2):
    """Power coefficients of component i from its increment dy, h f at both ends and
    Hairer's d2 (module docstring of `dopri5`)."""
    d0 = hf0 - dy
    d1 = dy - hf1 - d0
    dense[0, i] = hf0
    dense[1, i] = d1 + d2 - d0
    dense[2, i] = -d1 - 2.0 * d2
    dense[3, i] = d2
    for row in range(4, dense.shape[0]):
        dense[row, i] = 0.0


@register_jitable(inline='always')
def valve_dopri5_on(t, x, v, p, h, rtol, atol, pv, spec, piece, k1x, k1v, k1p, y1, dense):
    """One DOPRI5 step of size h [s] from (t, (x, v, p)) on `piece`, given f there
    (k1x, k1v, k1p): writes y1 and the dense rows (`dense.py`); returns the error norm,
    or inf for a non-finite step."""
    k2x, k2v, k2p = rhs_at(t + C2 * h, x + h * A21 * k1x, v + h * A21 * k1v,
                           p + h * A21 * k1p, spec, pv, piece)
    k3x, k3v, k3p = rhs_at(t + C3 * h, x + h * (A31 * k1x + A32 * k2x),
                           v + h * (A31 * k1v + A32 * k2v),
                           p + h * (A31 * k1p + A32 * k2p), spec, pv, piece)
    k4x, k4v, k4p = rhs_at(t + C4 * h, x + h * (A41 * k1x + A42 * k2x + A43 * k3x),
                           v + h * (A41 * k1v + A42 * k2v + A43 * k3v),
                           p + h * (A41 * k1p + A42 * k2p + A43 * k3p), spec, pv, piece)
    k5x, k5v, k5p = rhs_at(t + C5 * h,
                           x + h * (A51 * k1x + A52 * k2x + A53 * k3x + A54 * k4x),
                           v + h * (A51 * k1v + A52 * k2v + A53 * k3v + A54 * k4v),
                           p + h * (A51 * k1p + A52 * k2p + A53 * k3p + A54 * k4p),
                           spec, pv, piece)
    k6x, k6v, k6p = rhs_at(t + h,
                           x + h * (A61 * k1x + A62 * k2x + A63 * k3x + A64 * k4x + A65 * k5x),
                           v + h * (A61 * k1v + A62 * k2v + A63 * k3v + A64 * k4v + A65 * k5v),
                           p + h * (A61 * k1p + A62 * k2p + A63 * k3p + A64 * k4p + A65 * k5p),
                           spec, pv, piece)
    x1 = x + h * (B1 * k1x + B3 * k3x + B4 * k4x + B5 * k5x + B6 * k6x)
    v1 = v + h * (B1 * k1v + B3 * k3v + B4 * k4v + B5 * k5v + B6 * k6v)
    p1 = p + h * (B1 * k1p + B3 * k3p + B4 * k4p + B5 * k5p + B6 * k6p)
    k7x, k7v, k7p = rhs_at(t + h, x1, v1, p1, spec, pv, piece)
    ex = h * (E1 * k1x + E3 * k3x + E4 * k4x + E5 * k5x + E6 * k6x + E7 * k7x)
    ev = h * (E1 * k1v + E3 * k3v + E4 * k4v + E5 * k5v + E6 * k6v + E7 * k7v)
    ep = h * (E1 * k1p + E3 * k3p + E4 * k4p + E5 * k5p + E6 * k6p + E7 * k7p)
    err = finish_step(x, v, p, x1, v1, p1, ex, ev, ep, k1v, k7v, pv, rtol, atol, y1)
    if err == np.inf:
        return err
    # Shampine's quartic (Hairer's d0 = h k1 - dy, d1 = dy - h k7 - d0, d2 = h sum dd_i k_i)
    # in the power basis of `dense.py`: c1 = h k1, c2 = d1 + d2 - d0, c3 = -d1 - 2 d2, c4 = d2
    _quartic(dense, 0, x1 - x, h * k1x, h * k7x,
             h * (DD1 * k1x + DD3 * k3x + DD4 * k4x + DD5 * k5x + DD6 * k6x + DD7 * k7x))
    _quartic(dense, 1, v1 - v, h * k1v, h * k7v,
             h * (DD1 * k1v + DD3 * k3v + DD4 * k4v + DD5 * k5v + DD6 * k6v + DD7 * k7v))
    _quartic(dense, 2, p1 - p, h * k1p, h * k7p,
             h * (DD1 * k1p + DD3 * k3p + DD4 * k4p + DD5 * k5p + DD6 * k6p + DD7 * k7p))
    return err
