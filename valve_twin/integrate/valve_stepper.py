"""The valve's stepper: exponential on the stops, DOPRI5 where the valve is not stiff,
RODAS4 where it is.

Pure module (numpy + numba's register_jitable). Signature of the generic stepper
(`rodas4.rodas4_step`), so that the driver takes it as it is; rhs, jac, dfdt and ws are
not used.

Most of a chattering trajectory is not stiff at the step size its accuracy needs. In
free flight the fastest mode is the pressure's relaxation (|lambda| <~ 1e5 1/s against
steps of ~3-10 us); there the explicit DOPRI5 step (seven evaluations of f, no Jacobian
solve) takes 2-3x longer steps than RODAS4 at the same tolerance (`docs/integrator.md`).
On a stop the poppet rings in the penalty contact at 0.15-0.6 MHz: while that ringing
is visible at the lift tolerance (impacts, rebounds, micro-bounces), an exponential
Rosenbrock step (`valve_exprb`, exact for the linearised contact) takes it in steps of
up to half a period; where the poppet stays on a stop, or settles, RODAS4's L-stable
damping lets the step grow far beyond any period.

The method is chosen per attempt, from the state at the step's start and the step size
h the controller proposes:

- On a stop, exprb43 (`valve_exprb`) unless the contact is pinned or grazing
  (`valve_rodas4.velocity_in_energy_norm`: its ringing is weighted in the contact's
  energy norm, and RODAS4 damps it instead of following it). Where the contact has no
  oscillator mode (a soft impact_stiffness), the rules below apply.
- RODAS4 unless h rho <= 1.5 (STABILITY), with rho a bound of the Jacobian's spectral
  radius (`within_explicit_limit`: Fujiwara's, invariant to the states' units, and
  1.0-3.7x the true radius over the valve's states, median 1.6x). Within |h lambda| <= 1.5
  DOPRI5 is stable on the negative real axis (its limit there is 3.3) and amplifies an
  undamped oscillation by at most 1.003 per step (|R(1.5i)|; 1.03 at 2i, 1.44 at 3i),
  so a contact mode the step cannot see does not grow through it. A step asked for
  beyond the limit by less than SWITCH_BAND (2x) is shortened to the limit and taken
  explicitly: where DOPRI5 runs at its limit with err ~ 0.05, the controller asks for
  ~1.6x, and RODAS4 with its lower-order estimate rejected those steps (every third
  attempt of T2_F060_Q100, 2 629 rejections; with the band, 541 in all). A step size
  that outgrows the band hands over to RODAS4, one that shrinks below the limit hands
  back; the controller's state carries over.
- On a stop, DOPRI5 only where the net force pulls the poppet off it (the contact's
  quasi-static equilibrium lies outside the stop, `valve_rodas4.contact_depth` <= 0):
  a rebound that must end in lift-off. Where the equilibrium lies inside the stop the
  poppet may stay or bounce off it by a little; those micro-bounce sequences need the
  over-resolution RODAS4 gives them (with DOPRI5 there, at its own tolerance, the heavy
  poppets' micro-bounce cells moved to 1.2-2.5e-5 of the stroke from the reference).
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

from valve_twin.core import kernels as kn
from valve_twin.integrate import dopri5, rodas4, valve_exprb
from valve_twin.integrate.dense import CUT_ANYWHERE, CUT_NEVER
from valve_twin.integrate.valve_dopri5 import valve_dopri5_on
from valve_twin.integrate.valve_exprb import valve_exprb_on
from valve_twin.integrate.valve_rodas4 import (contact_depth, rhs_at, valve_rodas4_on,
                                               velocity_in_energy_norm)

STABILITY = 1.5     # the explicit step's limit of h rho (see the module docstring)
SWITCH_BAND = 2.0   # a stiff step is taken only if it is this much longer than that limit


@register_jitable
def within_explicit_limit(h, j10, j11, j12, j20, j22):
    """Whether h rho <= STABILITY for rho Fujiwara's bound of |lambda| of the valve's
    J = [[0, 1, 0], [j10, j11, j12], [j20, 0, j22]], h [s].

    det(lambda I - J) = lambda^3 + a2 lambda^2 + a1 lambda + a0 with a2 = -(j11 + j22),
    a1 = j11 j22 - j10, a0 = j10 j22 - j12 j20, and |lambda| <= rho = 2 max(|a2|,
    |a1|^(1/2), |a0 / 2|^(1/3)); compared term by term in powers of h (no roots).
    """
    limit = 0.5 * STABILITY / h
    return (abs(j11 + j22) <= limit and abs(j11 * j22 - j10) <= limit * limit
            and 0.5 * abs(j10 * j22 - j12 * j20) <= limit * limit * limit)


@register_jitable
def spectral_radius_bound(j10, j11, j12, j20, j22):
    """Fujiwara's bound rho [1/s] of `within_explicit_limit` itself."""
    return 2.0 * max(abs(j11 + j22), np.sqrt(abs(j11 * j22 - j10)),
                     np.cbrt(0.5 * abs(j10 * j22 - j12 * j20)))


@register_jitable
def valve_step(rhs, jac, dfdt, args, t, y, h, rtol, atol, y1, dense, ws):
    """One step of the valve from (t, y); see rodas4.rodas4_step for the contract. A step
    asked for just beyond the explicit limit (by less than SWITCH_BAND) is shortened to
    it and taken explicitly."""
    pv, spec = args
    x, v, p = y[0], y[1], y[2]
    j10, j11, j12, j20, j22 = kn.jacobian_entries(x, v, p, pv)
    piece = kn.piece_of(x, pv)                # every stage integrates the piece of y
    fx, fv, fp = rhs_at(t, x, v, p, spec, pv, piece)
    if piece != kn.PIECE_FREE and not velocity_in_energy_norm(x, v, fv, pv, rtol, atol):
        err, h_taken, cut_from = valve_exprb_on(t, x, v, p, h, rtol, atol, pv, spec, piece,
                                                fx, fv, fp, j10, j11, j12, j20, j22, y1,
                                                dense)
        if err >= 0.0:
            return err, valve_exprb.ORDER, valve_exprb.N_FEV_PER_STEP, 0, h_taken, cut_from
    allowed = (piece == kn.PIECE_FREE
               or contact_depth(x, fv, pv, pv[kn.P_MASS] / pv[kn.P_KI]) <= 0.0)
    explicit = allowed and within_explicit_limit(h, j10, j11, j12, j20, j22)
    if allowed and not explicit and within_explicit_limit(h / SWITCH_BAND, j10, j11, j12,
                                                          j20, j22):
        h = STABILITY / spectral_radius_bound(j10, j11, j12, j20, j22)
        explicit = True
    if explicit:
        err = valve_dopri5_on(t, x, v, p, h, rtol, atol, pv, spec, piece, fx, fv, fp, y1,
                              dense)
        return err, dopri5.ORDER, dopri5.N_FEV_PER_STEP, 0, h, CUT_ANYWHERE
    err = valve_rodas4_on(t, x, v, p, h, rtol, atol, pv, spec, piece, fx, fv, fp,
                          j10, j11, j12, j20, j22, y1, dense)
    return err, rodas4.ORDER, rodas4.N_FEV_PER_STEP, 1, h, CUT_NEVER
