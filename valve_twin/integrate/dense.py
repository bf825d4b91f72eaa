"""Dense output of one step, in the one form every stepper writes.

Pure module (numpy + numba's register_jitable). A step from y0 to y1 over [t0, t0 + h]
stores the power coefficients c_1..c_N of its continuous extension as the rows of
dense (shape (N_ROWS, n))::

    y(theta) = y0 + c_1 theta + c_2 theta^2 + ... + c_N theta^N,   0 <= theta <= 1

RODAS4's cubic (order 3) fills c_1..c_3, DOPRI5's quartic (Shampine 1986; order 4)
c_1..c_4, the exponential step's sextic (`valve_exprb`: it interpolates that step's
continuous solution, and the step's error test checks it) c_1..c_6; rows beyond a
method's degree are zero. In this basis the part of a step before a stop crossing, or
its continuation a little past its end, is the same polynomial with c_k scaled by
theta^k (`dense_restrict`), whatever its degree. The driver samples the output
grid, probes for crossings and restricts steps through this module only.
"""

from __future__ import annotations

from numba.extending import register_jitable

N_ROWS = 6

# A step says from which theta on it may be cut on its dense output (`driver`): anywhere,
# never, or from some fraction of the step on.
CUT_ANYWHERE = 0.0
CUT_NEVER = float('inf')


@register_jitable(inline='always')    # in the driver's loops: a call costs ~8 % there
def dense_eval(y0, dense, theta, out):
    """State at t0 + theta h from the step's start y0 and dense output (0 <= theta <= 1,
    or a little beyond 1 to continue it). Horner's scheme, written out for the N_ROWS = 6
    rows (a loop over them cost ~5 % of an attempt)."""
    for i in range(y0.size):
        out[i] = y0[i] + theta * (dense[0, i] + theta * (dense[1, i] + theta * (
            dense[2, i] + theta * (dense[3, i] + theta * (dense[4, i]
                                                          + theta * dense[5, i])))))


@register_jitable
def dense_restrict(y0, y1, dense, theta):
    """Make the step's y1 and dense output those of its part t0 -> t0 + theta h (or, for
    theta > 1, of its continuation): c_k -> c_k theta^k, y1 = y0 + sum_k c_k."""
    for i in range(y0.size):
        scale = theta
        total = 0.0
        for row in range(N_ROWS):
            dense[row, i] *= scale
            total += dense[row, i]
            scale *= theta
        y1[i] = y0[i] + total
