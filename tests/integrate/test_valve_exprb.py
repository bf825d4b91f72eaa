"""The exponential Rosenbrock step on the stops: its modes, phi functions, order, dense
output, and the hand-over where the contact has no oscillator mode."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp

from valve_twin.core import compiled
from valve_twin.core import kernels as kn
from valve_twin.core.flow_input import constant_flow, flow_at, sine_flow
from valve_twin.core.model import lpm_to_si, ValveModel
from valve_twin.core.params import ValveParams
from valve_twin.integrate import rodas4, valve_exprb
from valve_twin.integrate.dense import CUT_NEVER, dense_eval, N_ROWS
from valve_twin.integrate.valve_exprb import (contact_modes, NO_MODES, OMEGA_H_MAX, phi1234,
                                             phi1234_at_eighths, valve_exprb_on)
from valve_twin.integrate.valve_stepper import valve_step
from valve_twin.integrate.valve_system import valve_dfdt, valve_jac, valve_rhs

ATOL = np.array([1e-10, 1e-6, 0.1])
HEAVY = ValveModel(ValveParams(mass=0.0305))
X2 = HEAVY.params.lift_max
Q = lpm_to_si(500.0)
# mid-contact states of the sustained full-stroke chatter (heavy poppet, 500 L/min)
UPPER_HIT = (np.array([X2 + 1.114e-5, 24.3, 1.689e6]), kn.PIECE_UPPER)
SEAT_HIT = (np.array([-4.2e-5, -2.56, 3.587e6]), kn.PIECE_SEAT)


def _exprb(model, y, piece, h, spec=None):
    """(err, h taken, y1, dense, theta from which it may be cut) of one step from t = 0."""
    spec = constant_flow(Q) if spec is None else spec
    j = kn.jacobian_entries(y[0], y[1], y[2], model.pv)
    f0 = kn.derivatives_on(y[0], y[1], y[2], flow_at(0.0, spec), model.pv, piece)
    y1, dense = np.zeros(3), np.zeros((N_ROWS, 3))
    err, h_taken, cut_from = valve_exprb_on(0.0, y[0], y[1], y[2], h, 1e-6, ATOL, model.pv,
                                            spec, piece, *f0, *j, y1, dense)
    return err, h_taken, y1, dense, cut_from


def _reference(model, y, piece, h, spec):
    """The piece's RHS (continued past its stop) integrated tightly over [0, h]."""
    sol = solve_ivp(lambda t, s: kn.derivatives_on(s[0], s[1], s[2], flow_at(t, spec),
                                                   model.pv, piece),
                    (0.0, h), y, method='DOP853', rtol=1e-13, atol=[1e-17, 1e-12, 1e-6],
                    dense_output=True)
    assert sol.success
    return sol


def test_contact_modes_are_the_jacobians_eigenvalues():
    rng = np.random.default_rng(5)
    for model in (ValveModel(), HEAVY):
        for _ in range(300):
            on_seat = rng.random() < 0.5
            x = -rng.uniform(0, 5e-5) if on_seat else X2 + rng.uniform(0, 5e-5)
            y = np.array([x, rng.normal(0.0, 10.0), rng.uniform(-1e6, 2e7)])
            j = compiled.jacobian(y, model.pv)
            r, lam, ok = contact_modes(j[1, 0], j[1, 1], j[1, 2], j[2, 0], j[2, 2])
            assert ok
            eig = np.linalg.eigvals(j)
            real = eig[np.argmin(np.abs(eig.imag))]
            pair = eig[np.argmax(eig.imag)]
            assert r == pytest.approx(real.real, rel=1e-9, abs=1e-9 * abs(pair))
            assert lam == pytest.approx(pair, rel=1e-9)


@pytest.mark.parametrize('z', [1e-12, 0.3, -0.999, 1.001, 2.5, -40.0, 0.6 + 0.7j, -0.1 + 0.99j,
                               0.2 + 1.2j, -0.02 + 3.0j, -5.0 - 2.0j])
def test_phi_functions_match_the_exponential_of_the_augmented_matrix(z):
    """exp([[z, 1, 0, 0, 0], [0, 0, 1, 0, 0], ...]) has (e^z, phi1, .., phi4) as its first
    row (Al-Mohy & Higham); across the switch between series and closed form too."""
    a = np.diag(np.ones(4, dtype=complex), 1)
    a[0, 0] = z
    expected = scipy.linalg.expm(a)[0, 1:]
    assert np.allclose(phi1234(z), expected, rtol=1e-13, atol=0.0)
    if isinstance(z, float):
        assert np.allclose(phi1234(z), expected.real, rtol=1e-13, atol=0.0)


@pytest.mark.parametrize('z', [1e-9, 0.4, -2.0, -40.0, -1e3, 0.3 + 0.4j, -0.05 + 3.0j,
                               -0.5 + 1.6j, -60.0 + 3.0j])
def test_phi_functions_at_the_eighths_of_a_step_from_one_exponential(z):
    """The step's phi functions at theta z, theta = 1/8 .. 1, composed from theta = 1/8
    (`phi1234_of_sum`), match those evaluated at each theta."""
    thetas = np.arange(1, 9) / 8.0
    for theta, composed in zip(thetas, phi1234_at_eighths(z), strict=True):
        assert np.allclose(composed, phi1234(theta * z), rtol=1e-12, atol=0.0), theta


@pytest.mark.parametrize('state, steps', [(UPPER_HIT, (0.8e-6, 0.4e-6, 0.2e-6)),
                                          (SEAT_HIT, (3.2e-6, 1.6e-6, 0.8e-6))],
                         ids=['upper stop', 'seat'])
def test_the_step_has_order_four_and_an_honest_estimate(state, steps):
    """Local error O(h^5) against a tight reference (omega h = 0.1-1.8, where the error
    is above the reference's own), and never above the error estimate."""
    y, piece = state
    spec = constant_flow(Q)
    errors, norms = [], []
    for h in steps:
        err, h_taken, y1, _, _ = _exprb(HEAVY, y, piece, h)
        assert h_taken == h
        ref = _reference(HEAVY, y, piece, h, spec).y[:, -1]
        scale = ATOL + 1e-6 * np.maximum(np.abs(y), np.abs(ref))
        errors.append(np.sqrt(np.mean(((y1 - ref) / scale) ** 2)))
        norms.append(err)
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert rates.min() > 4.3, (errors, rates)
    assert np.all(np.array(errors) < np.array(norms))


def test_the_contact_oscillation_is_integrated_exactly():
    """An impact into the upper stop (the light poppet at 500 L/min) over 0.4 of a
    contact period (omega h = 2.5) in one accepted step, where RODAS4's error over the
    same step is four orders of magnitude above its tolerance."""
    model = ValveModel()
    y = np.array([model.params.lift_max + 1e-8, 0.5, 5.4e5])
    piece = kn.PIECE_UPPER
    lam = contact_modes(*kn.jacobian_entries(y[0], y[1], y[2], model.pv))[1]
    h = 2.5 / abs(lam)
    err, h_taken, y1, dense, _ = _exprb(model, y, piece, h)
    ref = _reference(model, y, piece, h, constant_flow(Q))
    assert h_taken == h and err < 1.0
    scale = ATOL + 1e-6 * np.abs(ref.y[:, -1])
    assert np.all(np.abs(y1 - ref.y[:, -1]) < scale)
    # the dense output: the lift and the pressure to their tolerance at every theta
    at = np.zeros(3)
    for theta in np.linspace(0.0, 1.0, 41):
        dense_eval(y, dense, theta, at)
        exact = ref.sol(theta * h)
        assert abs(at[0] - exact[0]) < scale[0]
        assert abs(at[2] - exact[2]) < scale[2]
    err_rodas = rodas4.rodas4_step(
        valve_rhs, valve_jac, valve_dfdt, (model.pv, constant_flow(Q)), 0.0, y, h, 1e-6,
        ATOL, np.zeros(3), np.zeros((N_ROWS, 3)), rodas4.workspace(3))[0]
    assert err_rodas > 1e3


@pytest.mark.parametrize('state, h, expected', [(UPPER_HIT, 0.8e-6, True),
                                                 (SEAT_HIT, 1.6e-6, True),
                                                 ((np.array([X2 + 1e-8, 0.5, 5.4e5]),
                                                   kn.PIECE_UPPER), 0.65e-6, False)],
                         ids=['impact', 'seat', 'slow touch'])
def test_a_step_may_be_cut_where_its_dense_output_holds_the_velocity(state, h, expected):
    """The step says it may be cut on its dense output from CUT_FROM of the step on (the
    driver then cuts it at a stop crossing there instead of redoing it) where the sextic
    holds every component to its own scale, the velocity too; a slow touch of the stop at
    omega h = 2.5 does not."""
    y, piece = state
    model = HEAVY if expected else ValveModel()
    err, h_taken, y1, dense, cut_from = _exprb(model, y, piece, h)
    assert err < 1.0 and h_taken == h
    ref = _reference(model, y, piece, h, constant_flow(Q))
    at = np.zeros(3)
    worst = 0.0
    for theta in np.linspace(0.0, 1.0, 81):
        dense_eval(y, dense, theta, at)
        exact = ref.sol(theta * h)
        scale = ATOL + 1e-6 * np.maximum(np.abs(y), np.abs(exact))
        worst = max(worst, np.max(np.abs(at - exact) / scale))
    assert cut_from == (valve_exprb.CUT_FROM if expected else CUT_NEVER)
    if expected:
        assert worst < 1.0
    else:
        assert worst > 1.0              # the velocity is off by more than its scale


def test_a_step_is_capped_at_half_an_oscillation():
    y, piece = UPPER_HIT
    lam = contact_modes(*kn.jacobian_entries(y[0], y[1], y[2], HEAVY.pv))[1]
    _, h_taken, _, _, _ = _exprb(HEAVY, y, piece, 1e-3)
    assert h_taken == pytest.approx(OMEGA_H_MAX / abs(lam), rel=1e-12)


def test_a_time_varying_flow_enters_the_step():
    """The f_t term: a steep flow ramp (the 8 Hz dyno sine at its zero crossing) is
    followed to the reference, and leaving it out would not be."""
    y, piece = SEAT_HIT
    spec = sine_flow(0.0, 8.0, lpm_to_si(5000.0))           # dQ/dt = 2 pi 8 Q_amp
    h = 0.8e-6
    err, _, y1, _, _ = _exprb(HEAVY, y, piece, h, spec)
    ref = _reference(HEAVY, y, piece, h, spec).y[:, -1]
    scale = ATOL + 1e-6 * np.abs(ref)
    assert err < 1.0 and np.all(np.abs(y1 - ref) < scale)
    _, _, y_const, _, _ = _exprb(HEAVY, y, piece, h, constant_flow(0.0))
    assert abs(y_const[2] - ref[2]) > 10.0 * scale[2]


def test_an_overdamped_contact_is_handed_to_another_method():
    """A soft stop (impact_stiffness 100 N/m: the contact mode is overdamped) has no
    oscillator pair: the step says so and the stepper takes RODAS4 or DOPRI5 instead."""
    soft = ValveModel(ValveParams(impact_stiffness=100.0))
    y = np.array([soft.params.lift_max + 1e-5, 0.5, 2e6])
    j = kn.jacobian_entries(y[0], y[1], y[2], soft.pv)
    assert not contact_modes(*j)[2]
    assert _exprb(soft, y, kn.PIECE_UPPER, 1e-7)[0] == NO_MODES
    y1, dense = np.zeros(3), np.zeros((N_ROWS, 3))
    err, order, n_fev, n_lu, _, _ = valve_step(valve_rhs, valve_jac, valve_dfdt,
                                            (soft.pv, constant_flow(Q)), 0.0, y, 1e-7, 1e-6,
                                            ATOL, y1, dense, rodas4.workspace(3))
    assert np.isfinite(err) and n_fev != valve_exprb.N_FEV_PER_STEP
