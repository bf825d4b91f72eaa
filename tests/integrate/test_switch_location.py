"""Locating a stop crossing on a step's dense output (`driver._locate`, ITP on the gap)."""

from __future__ import annotations

import numpy as np
import pytest

from valve_twin.integrate import driver as drv
from valve_twin.integrate.dense import N_ROWS

X_STOP = 1.0          # the region 0 is y[0] < X_STOP (a free flight towards a stop)


def _region(y, args):
    return 0 if y[0] < X_STOP else 1


def _gap(y, args, r):
    return X_STOP - y[0] if r == 0 else y[0] - X_STOP


def _label_gap(y, args, r):
    return 1.0 if _region(y, args) == r else -1.0


def _dense(coefficients):
    """Dense rows of a one-component step y(theta) = y0 + sum_k c_k theta^k, y0 = 0."""
    dense = np.zeros((N_ROWS, 1))
    dense[:len(coefficients), 0] = coefficients
    return dense


def _locate(dense, gap, lo=0.0, hi=1.0, tol=2.0 ** -48, y0=0.0):
    """(theta returned, number of gap evaluations) for a step from y0."""
    count = [0]

    def counted(y, args, r):
        count[0] += 1
        return gap(y, args, r)

    theta = drv._locate(_region, counted, None, 0, np.full(1, y0), dense, lo, hi, tol,
                        np.zeros(1))
    return theta, count[0]


def _state(dense, theta):
    out = np.zeros(1)
    drv.dense_eval(np.zeros(1), dense, theta, out)
    return out


@pytest.mark.parametrize('coefficients', [(1.3, 0.2, -0.1, 0.02),   # transversal, curved
                                          (0.4, 0.9),
                                          (2.5, -0.6, -0.3)])
def test_a_transversal_crossing_is_located_to_the_tolerance_in_few_evaluations(coefficients):
    dense = _dense(coefficients)
    theta, evaluations = _locate(dense, _gap)
    root = next(r.real for r in np.roots([*coefficients[::-1], -X_STOP])
                if abs(r.imag) < 1e-12 and 0.0 < r.real < 1.0)
    assert _region(_state(dense, theta), None) == 1           # just past the switch
    assert 0.0 <= theta - root <= 2.0 ** -48 + 1e-16
    assert evaluations <= 12
    # the labels alone (bisection) reach the same point in four times as many
    theta_labels, evaluations_labels = _locate(dense, _label_gap)
    assert theta_labels - root <= 2.0 ** -48 + 1e-16 and evaluations_labels >= 46


def test_a_grazing_crossing_takes_no_more_than_bisection():
    """The lift touches the stop nearly tangentially (a double root slightly perturbed):
    regula falsi alone creeps; ITP stays within bisection's count plus its slack."""
    eps = 1e-9
    # y(theta) = X_STOP - (theta - 0.4)^2 + eps: crosses at 0.4 - sqrt(eps)
    dense = _dense((0.8, -1.0))
    y0 = X_STOP - 0.16 + eps
    theta, evaluations = _locate(dense, _gap, hi=0.4, y0=y0)
    root = 0.4 - np.sqrt(eps)          # to ~1e-12: y is rounded at 1e-16, its slope 6e-5
    assert _region(y0 + _state(dense, theta), None) == 1
    assert abs(theta - root) < 1e-11
    bisections = int(np.ceil(np.log2(0.4 / 2.0 ** -48)))
    assert evaluations <= bisections + drv.ITP_SLACK + 3


def test_the_tolerance_follows_the_resolution_of_time():
    """2^-48 of a step at the start; 4 ulp of t where that is coarser (t = 1 s, h = 1 us)."""
    assert drv._theta_tol(0.0, 1e-6) == drv.THETA_TOL
    assert drv._theta_tol(1.0, 1e-6) == pytest.approx(4.0 * np.finfo(float).eps / 1e-6,
                                                      rel=1e-5)
