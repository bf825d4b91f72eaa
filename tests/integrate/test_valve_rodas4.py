"""The valve's scalar RODAS4 against the generic stepper, and its contact error weights."""

from __future__ import annotations

import numpy as np
import pytest

from numba.extending import register_jitable

from valve_twin.core import compiled
from valve_twin.core import kernels as kn
from valve_twin.core.flow_input import constant_flow, flow_at, flow_slope, sine_flow
from valve_twin.core.model import lpm_to_si, ValveModel
from valve_twin.integrate import rodas4
from valve_twin.integrate.dense import N_ROWS
from valve_twin.integrate.valve_rodas4 import (error_norm, pinned_depth, ringing_amplitude2,
                                              valve_rodas4_step)
from valve_twin.integrate.valve_system import valve_jac

ATOL = np.array([1e-10, 1e-6, 0.1])
MODEL = ValveModel()
X2 = MODEL.params.lift_max          # upper stop [m]; the seat is at lift_min = 0


@register_jitable
def _rhs_on_piece(t, y, args, out):
    """The valve's RHS on the smooth piece args[2] (what the valve stepper integrates)."""
    pv, spec, piece = args
    dx, dv, dp = kn.derivatives_on(y[0], y[1], y[2], flow_at(t, spec), pv, piece)
    out[0] = dx
    out[1] = dv
    out[2] = dp


@register_jitable
def _dfdt(t, y, args, out):
    out[0] = 0.0
    out[1] = 0.0
    out[2] = flow_slope(t, args[1]) / args[0][kn.P_BETA_V]


def _both(y, h, spec, rtol=1e-6):
    """(err, y1, dense) of the generic and of the valve stepper from the same state; the
    generic one integrates the smooth piece of y, as the valve stepper does."""
    out = []
    for step, args in ((rodas4.rodas4_step, (MODEL.pv, spec, kn.piece_of(y[0], MODEL.pv))),
                       (valve_rodas4_step, (MODEL.pv, spec))):
        y1, dense = np.zeros(3), np.zeros((N_ROWS, 3))
        err, order, _, _, h_taken, _ = step(_rhs_on_piece, valve_jac, _dfdt, args, 0.013, y, h,
                                         rtol, ATOL, y1, dense, rodas4.workspace(3))
        assert (order, h_taken) == (rodas4.ORDER, h)
        out.append((err, y1, dense))
    return out


@pytest.mark.parametrize('y', [
    (8e-4, 1.5, 2.0e6),           # free flight, opening
    (3e-4, -4.0, 1.2e6),          # free flight, closing fast
    (-2e-7, -3.0, 1.1e6),         # impact on the seat
    (X2 + 3e-6, 2.0, 6e5),        # impact on the upper stop
    (0.0, 0.0, 0.0),              # at rest, no pressure (the regularised root)
])
@pytest.mark.parametrize('h', [1e-9, 1e-7, 3e-6, 1e-4, 1e-2])
@pytest.mark.parametrize('spec', [constant_flow(lpm_to_si(100.0)),
                                  sine_flow(lpm_to_si(60.0), 8.0, lpm_to_si(10.0))])
def test_scalar_stepper_is_the_generic_method(y, h, spec):
    """Same stages and coefficients; only the 3x3 solves differ (closed form vs LU)."""
    (e_gen, y_gen, d_gen), (e_val, y_val, d_val) = _both(np.array(y), h, spec)
    # Within 1e-4 of the step's tolerance scale, or of rounding on the stages' size (a
    # step far beyond the contact period sums stages of +-50 m/s to a velocity of mm/s);
    # a wrong stage or coefficient would be off by O(scale).
    scale = ATOL + 1e-6 * np.maximum(np.abs(y), np.abs(y_gen))
    bound = 1e-4 * scale + 1e-9 * np.abs(d_gen).max(axis=0)
    assert np.all(np.abs(y_val - y_gen) <= bound), (y_val - y_gen) / bound
    assert np.all(np.abs(d_val - d_gen) <= bound), (d_val - d_gen) / bound
    # the error norm decides accept/reject at 1; far below that it is rounding noise
    assert e_val == pytest.approx(e_gen, rel=1e-5, abs=1e-4)


def test_pinned_ringing_is_weighted_by_the_contact_energy():
    """Pinned on the upper stop with a small ringing: the velocity error counts as lift."""
    pv = MODEL.pv
    q = lpm_to_si(500.0)
    p = 5.4e5
    f_eq = compiled.rhs(np.array([X2, 0.0, p]), q, pv)[1] * MODEL.params.mass
    depth = f_eq / MODEL.params.impact_stiffness        # quasi-static penetration [m]
    assert depth > 1e-9
    inv_w2 = MODEL.params.mass / MODEL.params.impact_stiffness
    w = 1.0 / np.sqrt(inv_w2)
    ringing = 0.05 * depth * w                          # velocity amplitude of the ringing
    y = np.array([X2 + depth, ringing, p])
    acc = compiled.rhs(y, q, pv)[1]
    assert pinned_depth(y[0], y[1], acc, pv, inv_w2) == pytest.approx(depth, rel=1e-3)
    (e_gen, _, _), (e_val, _, _) = _both(y, 2e-6, constant_flow(q))
    assert e_val < 0.1 * e_gen, (e_val, e_gen)         # the ringing is not resolved
    # an impact (ringing amplitude above the depth) is resolved at the mixed scale
    hit = np.array([X2 + depth, 40.0 * depth * w, p])
    assert pinned_depth(hit[0], hit[1], compiled.rhs(hit, q, pv)[1], pv, inv_w2) == 0.0
    (e_gen, _, _), (e_val, _, _) = _both(hit, 2e-8, constant_flow(q))
    assert e_val == pytest.approx(e_gen, rel=1e-5)
    # in flight there is no contact mode
    assert pinned_depth(0.5 * X2, 0.0, 0.0, pv, inv_w2) == 0.0


def test_a_grazing_contact_is_weighted_by_the_contact_energy():
    """On the upper stop with the net force about zero (the poppet rests on it, neither
    pressed in nor pulled off): the velocity error of a ringing well below the lift scale
    counts as the lift error it makes, that of a ringing the lift tolerance can see (or
    of any state in flight) at the mixed scale."""
    pv = MODEL.pv
    q = lpm_to_si(50.0)
    inv_w2 = MODEL.params.mass / MODEL.params.impact_stiffness
    w = 1.0 / np.sqrt(inv_w2)
    # the pressure at which A_p p balances the other forces at the stop (bisection)
    lo, hi = 0.0, 1e7
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if compiled.rhs(np.array([X2, 0.0, mid]), q, pv)[1] < 0 else (lo, mid)
    p = 0.5 * (lo + hi)
    sx = ATOL[0] + 1e-6 * X2                            # the lift's error scale [m]
    ev = 1e-5                                           # a velocity error [m/s]
    for x, amplitude, grazing in ((X2, 0.05 * sx, True), (X2, 4.0 * sx, False),
                                  (0.5 * X2, 0.05 * sx, False)):
        v = amplitude * w                               # crossing x at full speed
        acc = compiled.rhs(np.array([x, v, p]), q, pv)[1]
        assert pinned_depth(x, v, acc, pv, inv_w2) == 0.0          # not pinned
        sv = ATOL[1] + 1e-6 * abs(v)                    # the mixed scale
        err = error_norm(x, v, p, x, v, p, 0.0, ev, 0.0, acc, acc, pv, 1e-6, ATOL)
        if grazing:
            assert err == pytest.approx(ev / (sx * w) / np.sqrt(3.0), rel=1e-9)
            assert err < 1e-3 * ev / sv
        else:
            assert err == pytest.approx(ev / sv / np.sqrt(3.0), rel=1e-9)
    assert ringing_amplitude2(0.5 * X2, 0.0, 0.0, pv, inv_w2) == np.inf   # no contact mode
