"""Tangent integration of the valve: augmented Jacobian, Liouville, fixed-point exponents."""

from __future__ import annotations

import numpy as np
import pytest

from valve_twin.chaos import lyapunov_spectrum_of
from valve_twin.core.equilibria import primary_equilibrium, solve_equilibria
from valve_twin.core.flow_input import constant_flow
from valve_twin.core.model import ValveModel, lpm_to_si
from valve_twin.core.params import ValveParams
from valve_twin.integrate import tangent_flow as tf
from valve_twin.integrate.valve_tangent import valve_tangent_system


@pytest.fixture(scope='module')
def system():
    model = ValveModel(ValveParams(mass=0.0305))
    return valve_tangent_system(model, constant_flow(lpm_to_si(100.0)))


@pytest.mark.parametrize('y', [[1.0e-3, 2.4, 2.15e4], [ValveParams.lift_max + 1e-6, -1.0, 1e6],
                               [-2e-7, 0.3, 4e5], [5e-4, 1.0, 5.0]])
def test_augmented_jacobian_matches_differences_of_the_augmented_rhs(system, y):
    """Away from the kinks the engine's exact augmented Jacobian (with the second
    derivatives of f) agrees with central differences of the augmented field."""
    n, k = 3, 3
    eps = np.maximum(tf.FD_STEP * system.scale, 1e-300)
    args = tf.make_args(system.functions, system.params, n, k, eps)
    rng = np.random.default_rng(4)
    z = np.concatenate([y, rng.standard_normal(n * k) * np.tile(system.scale, k), [0.0]])
    jac = np.zeros((13, 13))
    tf.tangent_jac(0.0, z, args, jac)
    scale = np.concatenate([system.scale, np.tile(system.scale, k), [1.0]])
    num = np.zeros((13, 13))
    fp, fm = np.zeros(13), np.zeros(13)
    for m in range(13):
        h = 1e-7 * scale[m]
        zp, zm = z.copy(), z.copy()
        zp[m] += h
        zm[m] -= h
        tf.tangent_rhs(0.0, zp, args, fp)
        tf.tangent_rhs(0.0, zm, args, fm)
        num[:, m] = (fp - fm) / (2 * h)
    big = np.abs(num) > 1e-6 * np.abs(num).max()
    rel = np.abs(jac - num)[big] / np.abs(num)[big]
    assert rel.max() < 1e-4


def test_exponents_of_a_settled_valve_are_the_eigenvalue_real_parts():
    model = ValveModel(ValveParams())
    q = lpm_to_si(10.0)
    eq = primary_equilibrium(solve_equilibria(model, q))
    y_eq = eq.y
    eig = eq.eigenvalues
    assert eq.on_stop is None and eq.residual < 1e-9
    expected = np.sort(eig.real)[::-1]
    system = valve_tangent_system(model, constant_flow(q), rtol=1e-8)
    result = lyapunov_spectrum_of(system, y_eq, 0.05, t_transient=0.01, renorm_dt=2e-5,
                                  rtol=1e-8)
    assert result.exponents == pytest.approx(expected, rel=0.02, abs=50.0)
    assert result.exponent_sum == pytest.approx(result.trace_average[-1], rel=1e-6)


def test_chattering_valve_sum_rule_and_resumable_batches(system):
    """Across stop impacts the sum of exponents still equals the mean trace (Liouville),
    and a run split into batches of renormalisations is the same as one."""
    from valve_twin.chaos import _intervals
    one = lyapunov_spectrum_of(system, np.zeros(3), 0.01, t_transient=0.01, renorm_dt=2e-5,
                               rtol=1e-6)
    assert one.exponent_sum == pytest.approx(one.trace_average[-1], rel=1e-5)
    old = _intervals.BATCH
    _intervals.BATCH = 37
    try:
        split = lyapunov_spectrum_of(system, np.zeros(3), 0.01, t_transient=0.01,
                                     renorm_dt=2e-5, rtol=1e-6)
    finally:
        _intervals.BATCH = old
    np.testing.assert_array_equal(split.exponents, one.exponents)
    assert split.steps == one.steps
