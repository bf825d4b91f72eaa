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


def test_flow_units_convert_exactly():
    from valve_twin.core.model import lpm_to_si, si_to_lpm
    assert lpm_to_si(60.0) == pytest.approx(1e-3, rel=1e-15)
    assert si_to_lpm(1e-3) == pytest.approx(60.0, rel=1e-15)
    np.testing.assert_allclose(si_to_lpm(lpm_to_si(np.array([7.0, -500.0]))), [7.0, -500.0])


def test_pack_puts_every_parameter_and_derived_constant_in_its_slot():
    from valve_twin.core import kernels as kn
    from valve_twin.core.model import pack
    prm = ValveParams(mass=2e-3, spring_stiffness=150.0, impact_stiffness=2e9, damping=3.0,
                      pretension=0.5, pressure_area=8e-5, bleed_area=3e-6, cd_valve_max=0.7,
                      cd_bleed_max=0.65, momentum_coefficient=0.25, density=850.0,
                      compressibility=8e-10, viscosity=3e-5, control_volume=2e-4,
                      lift_min=1e-4, lift_max=2e-3, discharge_law='tanh',
                      critical_flow_number=900.0, pressure_regularisation=20.0)
    pv = pack(prm)
    want = {kn.P_MASS: 2e-3, kn.P_K: 150.0, kn.P_KI: 2e9, kn.P_C: 3.0, kn.P_F0: 0.5,
            kn.P_AP: 8e-5, kn.P_AB: 3e-6, kn.P_CDV: 0.7, kn.P_CDB: 0.65, kn.P_CF: 0.25,
            kn.P_RHO: 850.0, kn.P_BETA_V: 8e-10 * 2e-4, kn.P_NU: 3e-5, kn.P_X1: 1e-4,
            kn.P_X2: 2e-3, kn.P_S: prm.flow_area_factor * np.pi * prm.valve_diameter,
            kn.P_LAW: 1.0, kn.P_LCRIT: 900.0, kn.P_PREG: 20.0,
            kn.P_DHB: np.sqrt(4 * 3e-6 / np.pi), kn.P_UREG: np.sqrt(2 * 20.0 / 850.0),
            kn.P_INV_RHO: 1 / 850.0, kn.P_INV_PREG: 1 / 20.0, kn.P_INV_MASS: 1 / 2e-3,
            kn.P_INV_BETA_V: 1 / (8e-10 * 2e-4), kn.P_GAIN_FM: 2 * 0.25 / 8e-5}
    assert pv.shape == (kn.N_PACKED,) and len(want) == kn.N_PACKED
    for slot, value in want.items():
        assert pv[slot] == pytest.approx(value, rel=1e-15), slot
    assert pack(ValveParams())[kn.P_LAW] == 0.0                     # 'constant'


def test_flows_and_net_force_at_a_known_state(model):
    prm = model.params
    y = np.array([0.5 * prm.lift_max, 0.0, 2e5])
    q_v, q_b = model.flows(y)
    # above p_r the orifices are sqrt laws: Q = C_d A sqrt(2 p / rho)
    root = np.sqrt(2 * 2e5 / prm.density)
    assert q_b == pytest.approx(prm.cd_bleed_max * prm.bleed_area * root, rel=1e-12)
    assert q_v == pytest.approx(prm.cd_valve_max * prm.perimeter * y[0] * root, rel=1e-12)
    # m v' = A_p p + F_m - k x - F_0 - c v with F_m = 2 C_f (C_d S x)^2 p / A_p
    f_m = 2 * prm.momentum_coefficient * (prm.cd_valve_max * prm.perimeter * y[0]) ** 2 \
        * 2e5 / prm.pressure_area
    want = prm.pressure_area * 2e5 + f_m - prm.spring_stiffness * y[0] - prm.pretension
    assert model.net_force(y) == pytest.approx(want, rel=1e-12)
    assert model.rhs(y, 0.0)[1] == pytest.approx(want / prm.mass, rel=1e-12)


def test_the_scaled_residual_of_each_imbalance():
    from valve_twin.core.equilibria import solve_equilibria
    model = ValveModel(ValveParams())
    prm = model.params
    eq = solve_equilibria(model, 50 * 1 / 60000)[0]
    assert model.residual_scaled(eq.y, eq.q) < 1e-9
    omega = np.sqrt(prm.spring_stiffness / prm.mass)
    moving = eq.y + np.array([0.0, 1e-3, 0.0])          # only x' = v is off
    assert model.residual_scaled(moving, eq.q) >= 1e-3 / (prm.stroke * omega) * 0.999
    # a seated valve at rest with no flow and no pressure: the pretension balances the seat
    rest = np.zeros(3)
    q = 1e-4
    res = model.residual_scaled(rest, q)
    # p' = q / (beta V) there, so beta V |p'| / (|q| + 0 + 0) = 1
    assert res == pytest.approx(1.0, rel=1e-9)
