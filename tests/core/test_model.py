"""The valve RHS and analytic Jacobian: finite differences, numba, vectorisation, invariants."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from valve_twin.core import compiled
from valve_twin.core import kernels as kn
from valve_twin.core.model import lpm_to_si, ValveModel
from valve_twin.core.params import ValveParams

X1, X2 = ValveParams.lift_min, ValveParams.lift_max     # the baseline stops [m]
P_R = ValveParams().pressure_regularisation
LIFTS = [1e-4, 5e-4, 1.2e-3,                      # inside the stroke
         X1 + 1e-8, X1 - 1e-9, X1 - 1e-7,         # just open / pressed onto the seat
         X2 - 1e-8, X2 + 1e-9, X2 + 1e-7]         # just below / pressed onto the upper stop
PRESSURES = [2e5, 5e3, 50.0, P_R * 1.01, P_R * 0.99, 3.0, 0.2,   # large to below p_r
             -0.2, -3.0, -500.0, -2e5]                          # rebound
VELOCITIES = [0.0, -0.4, 1.3]
LAWS = ['constant', 'tanh']


def numeric_jacobian(model: ValveModel, y: np.ndarray, q: float) -> np.ndarray:
    """Central differences with steps well inside the smooth piece around y."""
    near_stop = min(abs(y[0] - X1), abs(y[0] - X2))
    steps = np.array([min(1e-9, 0.05 * near_stop),
                      max(abs(y[1]), 1e-3) * 1e-6,
                      max(abs(y[2]), 1e-2) * 1e-6])
    jac = np.empty((3, 3))
    for j in range(3):
        dy = np.zeros(3)
        dy[j] = steps[j]
        jac[:, j] = (model.rhs(y + dy, q) - model.rhs(y - dy, q)) / (2 * steps[j])
    return jac


@pytest.mark.parametrize('law', LAWS)
def test_jacobian_matches_finite_differences_everywhere(law):
    model = ValveModel(ValveParams(discharge_law=law))
    q = 0.0           # J does not depend on q; q = 0 keeps p' free of cancellation
    worst = 0.0
    for x, p, v in itertools.product(LIFTS, PRESSURES, VELOCITIES):
        y = np.array([x, v, p])
        exact = model.jacobian(y)
        approx = numeric_jacobian(model, y, q)
        row_scale = np.abs(exact).sum(axis=1, keepdims=True) + 1e-30
        err = np.max(np.abs(exact - approx) / row_scale)
        worst = max(worst, err)
        assert err < 1e-5, (law, y, exact, approx)
    assert worst > 0.0          # the comparison was made, not skipped


def test_jacobian_sees_the_contact_stiffness():
    model = ValveModel()
    m, k_i = model.params.mass, model.params.impact_stiffness
    inside = model.jacobian(np.array([1e-3, 0.0, 1e4]))
    on_stop = model.jacobian(np.array([X2 + 1e-9, 0.0, 1e4]))
    assert on_stop[1, 0] - inside[1, 0] == pytest.approx(-k_i / m, rel=1e-3)


@pytest.mark.parametrize('law', LAWS)
def test_numba_compiled_equals_numpy(law):
    model = ValveModel(ValveParams(discharge_law=law))
    rng = np.random.default_rng(1)
    for _ in range(50):
        y = np.array([rng.uniform(-1e-6, 2e-3), rng.normal(0, 1), rng.uniform(-1e5, 1e6)])
        q = rng.uniform(-1e-3, 1e-2)
        np.testing.assert_allclose(compiled.rhs(y, q, model.pv), model.rhs(y, q), rtol=1e-13)
        np.testing.assert_allclose(compiled.jacobian(y, model.pv), model.jacobian(y),
                                   rtol=1e-13, atol=1e-300)


def test_rhs_and_jacobian_vectorise_over_trailing_axes(model):
    rng = np.random.default_rng(2)
    ys = np.stack([rng.uniform(-1e-6, 2e-3, 40), rng.normal(0, 1, 40),
                   rng.uniform(-1e4, 1e6, 40)])
    qs = rng.uniform(0, 1e-2, 40)
    batch_f = model.rhs(ys, qs)
    batch_j = model.jacobian(ys)
    assert batch_f.shape == (3, 40) and batch_j.shape == (3, 3, 40)
    for i in range(40):
        np.testing.assert_array_equal(batch_f[:, i], model.rhs(ys[:, i], qs[i]))
        np.testing.assert_array_equal(batch_j[..., i], model.jacobian(ys[:, i]))


def test_pressure_rises_at_the_flow_rate_when_closed_at_zero_pressure(model):
    q = lpm_to_si(10.0)
    dp = model.rhs(np.zeros(3), q)[2]
    assert dp == pytest.approx(q / (7.6e-10 * 1e-4), rel=1e-14)


def test_no_flow_through_a_closed_valve(model):
    for x in (X1, X1 - 1e-9, X1 - 1e-6):
        q_v, q_b = model.flows(np.array([x, 0.0, 3e5]))
        assert q_v == 0.0 and q_b > 0.0


def test_momentum_force_opens_the_valve_for_positive_pressure(model):
    rng = np.random.default_rng(3)
    x = rng.uniform(0, X2, 200)
    p = rng.uniform(0, 1e7, 200)
    f_m = kn.fluid_terms(x, p, model.pv)[2]
    assert np.all(f_m >= 0.0)


def test_regularised_orifice_root_is_c1_and_exact_above_p_r(model):
    rho = model.params.density
    pv = model.pv
    eps = 1e-9 * P_R
    u_lo, du_lo = kn.orifice_velocity(P_R - eps, pv)
    u_hi, du_hi = kn.orifice_velocity(P_R + eps, pv)
    assert u_lo == pytest.approx(u_hi, rel=1e-8) and du_lo == pytest.approx(du_hi, rel=1e-6)
    p = np.array([P_R, 50.0, 3e5])
    u, _ = kn.orifice_velocity(p, pv)
    np.testing.assert_allclose(u, np.sqrt(2 * p / rho), rtol=1e-15)
    u_neg, du_zero = kn.orifice_velocity(np.array([-3e5, 0.0]), pv)
    assert u_neg[0] == -np.sqrt(2 * 3e5 / rho) and u_neg[1] == 0.0
    assert np.isfinite(du_zero).all() and du_zero[1] > 0


@pytest.mark.parametrize('law', LAWS)
def test_rebound_states_give_finite_derivatives(law):
    model = ValveModel(ValveParams(discharge_law=law))
    for x, p, q in itertools.product([X1 - 1e-7, X1, 1e-4, X2], [-1e6, -1.0, 0.0],
                                     [-lpm_to_si(100), 0.0]):
        y = np.array([x, 0.0, p])
        assert np.isfinite(model.rhs(y, q)).all()
        assert np.isfinite(model.jacobian(y)).all()
