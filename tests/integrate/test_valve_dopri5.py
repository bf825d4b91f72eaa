"""The valve's explicit DOPRI5 step: order of the step and of its dense output."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from valve_twin.core import kernels as kn
from valve_twin.core.flow_input import constant_flow, flow_at
from valve_twin.core.model import lpm_to_si, ValveModel
from valve_twin.integrate import dopri5
from valve_twin.integrate.dense import dense_eval, N_ROWS
from valve_twin.integrate.valve_dopri5 import valve_dopri5_on
from valve_twin.integrate.valve_rodas4 import rhs_at

MODEL = ValveModel()
SPEC = constant_flow(lpm_to_si(500.0))
Y_FLIGHT = np.array([4e-4, 3.0, 2.5e6])        # opening, in free flight
T_END = 4e-5                                   # [s]: stays between the stops
ATOL = np.array([1e-10, 1e-6, 0.1])


def _reference(t):
    def f(tt, y):
        return kn.derivatives_on(y[0], y[1], y[2], flow_at(tt, SPEC), MODEL.pv,
                                 kn.PIECE_FREE)
    sol = solve_ivp(f, (0.0, T_END), Y_FLIGHT, method='DOP853', rtol=1e-13,
                    atol=ATOL * 1e-7, dense_output=True)
    return sol.sol(t)


def _fixed_steps(n):
    """(error at T_END, max error of the dense output at mid-step, max err norm)."""
    h = T_END / n
    y, y1, dense, mid = Y_FLIGHT.copy(), np.empty(3), np.zeros((N_ROWS, 3)), np.empty(3)
    dense_err, err_max = 0.0, 0.0
    scale = np.array([1e-3, 10.0, 1e6])
    for i in range(n):
        f0 = rhs_at(i * h, y[0], y[1], y[2], SPEC, MODEL.pv, kn.PIECE_FREE)
        err = valve_dopri5_on(i * h, y[0], y[1], y[2], h, 1e-6, ATOL, MODEL.pv, SPEC,
                              kn.PIECE_FREE, *f0, y1, dense)
        err_max = max(err_max, err)
        dense_eval(y, dense, 0.5, mid)
        dense_err = max(dense_err, float(np.max(np.abs(mid - _reference((i + 0.5) * h))
                                                / scale)))
        y = y1.copy()
    return float(np.max(np.abs(y - _reference(T_END)) / scale)), dense_err, err_max


def test_order_five_with_an_order_four_dense_output():
    ns = np.array([4, 8, 16, 32])
    res = np.array([_fixed_steps(n) for n in ns])
    slope_step = -np.polyfit(np.log(ns), np.log(res[:, 0]), 1)[0]
    slope_dense = -np.polyfit(np.log(ns), np.log(res[:, 1]), 1)[0]
    slope_err = -np.polyfit(np.log(ns), np.log(res[:, 2]), 1)[0]
    assert 4.5 < slope_step < 6.0, slope_step     # order 5 (order-4 dense output and
    assert 3.7 < slope_dense < 6.0, slope_dense   # the order-4 estimate: local h^5)
    assert 4.3 < slope_err < 6.0, slope_err


def test_the_coefficients_give_dopri5s_stability_function():
    """R(z) = 1 + z b^T (I - z A)^-1 1 from the tableau equals sum_{k<=5} z^k/k! + z^6/600
    (order 5 on linear problems; a wrong coefficient changes it), with the limits the
    docstrings quote: -3.3 on the real axis, |R(1.5i)| = 1.003."""
    d = dopri5
    a = np.zeros((6, 6))
    a[1, :1] = [d.A21]
    a[2, :2] = [d.A31, d.A32]
    a[3, :3] = [d.A41, d.A42, d.A43]
    a[4, :4] = [d.A51, d.A52, d.A53, d.A54]
    a[5, :5] = [d.A61, d.A62, d.A63, d.A64, d.A65]
    b = np.array([d.B1, 0.0, d.B3, d.B4, d.B5, d.B6])
    c = np.array([0.0, d.C2, d.C3, d.C4, d.C5, 1.0])
    np.testing.assert_allclose(a.sum(axis=1), c, atol=1e-15)
    e = np.array([d.E1, 0.0, d.E3, d.E4, d.E5, d.E6, d.E7])
    assert abs(e.sum()) < 1e-15                 # b - b_hat: both weights sum to one

    def r(z):
        return 1.0 + z * b @ np.linalg.solve(np.eye(6) - z * a, np.ones(6))

    def r_poly(z):
        return sum(z ** k / math.factorial(k) for k in range(6)) + z ** 6 / 600.0

    for z in (-3.3, -1.0, 0.7j, 1.5j, -0.4 + 2.0j):
        assert r(z) == pytest.approx(r_poly(z), rel=1e-12, abs=1e-12)
    assert abs(r(-3.30)) < 1.0 < abs(r(-3.32))
    assert abs(r(1.5j)) == pytest.approx(1.003, abs=5e-4)
