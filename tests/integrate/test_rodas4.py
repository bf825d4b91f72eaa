"""The RODAS4 integrator: order, accuracy on the valve, cost caps, chunking, failure status."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from valve_twin.contract import OUTPUT_RATE_HZ
from valve_twin.core.flow_input import constant_flow, sine_flow
from valve_twin.core.model import lpm_to_si, ValveModel
from valve_twin.core.params import ValveParams
from valve_twin.errors import IntegrationError
from valve_twin.integrate import rodas4
from valve_twin.integrate.dense import dense_eval, N_ROWS
from valve_twin.integrate.reference import simulate_radau
from valve_twin.integrate.session import advance, simulate_rodas, ValveSession
from valve_twin.integrate.status import Status

A_LINEAR = np.array([[-0.5, 2.0, 0.0], [-2.0, -0.5, 0.3], [0.1, 0.0, -50.0]])
Y0_LINEAR = np.array([1.0, 0.5, -0.2])


def fun_linear(t, y, args, out):
    out[:] = A_LINEAR @ y


def jac_linear(t, y, args, out):
    out[:, :] = A_LINEAR


def dfdt_linear(t, y, args, out):
    out[:] = 0.0


def _fixed_step_error(n_steps: int, t_end: float = 2.0) -> tuple[float, float]:
    """Errors at t_end and of the dense output at mid-step, with n fixed steps."""
    h = t_end / n_steps
    ws = rodas4.workspace(3)
    y = Y0_LINEAR.copy()
    y1, dense, mid = np.empty(3), np.empty((N_ROWS, 3)), np.empty(3)
    atol = np.ones(3)
    dense_err = 0.0
    for i in range(n_steps):
        rodas4.rodas4_step(fun_linear, jac_linear, dfdt_linear, (), i * h, y, h, 1e-6,
                           atol, y1, dense, ws)
        dense_eval(y, dense, 0.5, mid)
        exact_mid = expm((i + 0.5) * h * A_LINEAR) @ Y0_LINEAR
        dense_err = max(dense_err, float(np.max(np.abs(mid - exact_mid))))
        y = y1.copy()
    return float(np.max(np.abs(y - expm(t_end * A_LINEAR) @ Y0_LINEAR))), dense_err


def test_convergence_order_on_a_linear_system_against_expm():
    ns = np.array([20, 40, 80, 160])
    errors = np.array([_fixed_step_error(n) for n in ns])
    slope_step = -np.polyfit(np.log(ns), np.log(errors[:, 0]), 1)[0]
    slope_dense = -np.polyfit(np.log(ns), np.log(errors[:, 1]), 1)[0]
    assert 3.5 < slope_step < 4.8, slope_step          # order 4
    assert 2.5 < slope_dense < 4.8, slope_dense        # dense output: order 3 (or better)


def test_l_stability_damps_the_stiff_mode_at_large_steps():
    """One step with h lambda = -1e8 must not amplify the stiff component (L-stable)."""
    a = np.diag([-1e8, -1.0, -1.0])
    ws = rodas4.workspace(3)
    y1, dense = np.empty(3), np.empty((N_ROWS, 3))

    def f(t, y, args, out):
        out[:] = a @ y

    def j(t, y, args, out):
        out[:, :] = a

    rodas4.rodas4_step(f, j, dfdt_linear, (), 0.0, np.ones(3), 1.0, 1e-6,
                       np.ones(3), y1, dense, ws)
    assert abs(y1[0]) < 1e-6
    assert y1[1] == pytest.approx(np.exp(-1.0), rel=0.05)


@pytest.mark.parametrize('overrides, q_lpm', [
    ({}, 8.0), pytest.param({}, 500.0, marks=pytest.mark.slow),        # Radau: ~17 s each
    pytest.param({'pretension': 30.0}, 500.0, marks=pytest.mark.slow)])
def test_accuracy_against_scipy_radau_reference(overrides, q_lpm):
    """A stable and two pinned cells: within 1e-5 of the stroke of a tight Radau run.

    The reference runs at rtol 1e-8: against it our error is the one measured against
    Radau at 1e-10 to within 5e-8 of the stroke (4.99e-6, 3.16e-6 and 1.2e-7 in these
    cells), and the two 500 L/min references take 12-14 s instead of 31-34 s."""
    model = ValveModel(ValveParams(**overrides))
    ours = simulate_rodas(model, constant_flow(lpm_to_si(q_lpm)), 0.02)
    ref = simulate_radau(model, lpm_to_si(q_lpm), 0.02, rtol=1e-8)
    err = np.max(np.abs(ours.x - ref.x)) / model.params.stroke
    assert err < 1e-5, err
    assert ours.y[-1, 2] == pytest.approx(ref.y[-1, 2], rel=1e-5)


def test_chattering_cell_keeps_the_reference_frequency():
    """m = 0.0205 kg at 100 L/min chatters at ~700 Hz; rtol 1e-6 keeps the frequency."""
    model = ValveModel(ValveParams(mass=0.0205))
    spec = constant_flow(lpm_to_si(100.0))
    ours = simulate_rodas(model, spec, 0.06)
    ref = simulate_rodas(model, spec, 0.06, rtol=1e-10, atol=np.array([1e-14, 1e-10, 1e-5]))

    def frequency(x):
        tail = x[ours.t > 0.02] - x[ours.t > 0.02].mean()
        spec_ = np.abs(np.fft.rfft(tail * np.hanning(tail.size), 16 * tail.size))
        return np.argmax(spec_[1:]) + 1

    f_ours, f_ref = frequency(ours.x), frequency(ref.x)
    assert abs(f_ours - f_ref) / f_ref < 0.01
    hz = f_ref / (16 * np.sum(ours.t > 0.02)) * OUTPUT_RATE_HZ
    assert 400 < hz < 1200                             # the paper's heavy-poppet band


@pytest.mark.slow                              # a Radau reference at rtol 1e-10: ~17 s
def test_stop_crossings_are_located_on_the_trajectory():
    model = ValveModel()
    ours = simulate_rodas(model, constant_flow(lpm_to_si(50.0)), 0.01)
    ref = simulate_radau(model, lpm_to_si(50.0), 0.01, rtol=1e-10)
    assert ours.t_first_stop == pytest.approx(ref.t_first_stop, abs=1e-7)


@pytest.mark.parametrize('overrides, q_lpm, max_nfev, max_rejected', [
    ({}, 8.0, 3_000, 50),                       # stable, smooth
    ({}, 500.0, 300_000, 1_400),                # pinned after a bouncing opening
    ({'mass': 0.0105}, 50.0, 300_000, 3_000),   # heavy poppet: micro-bounces at the stop
])
def test_evaluation_counts_stay_capped(overrides, q_lpm, max_nfev, max_rejected):
    """Caps 3-10x above the measured cost: a broken stiff path needs orders more. The
    rejections are capped at about 2x the measured (664 and 1 395 in the two bouncing
    cells): steps whose stages saw the switching contact force (before one smooth piece
    per step) took 1 757 and 4 961."""
    model = ValveModel(ValveParams(**overrides))
    traj = simulate_rodas(model, constant_flow(lpm_to_si(q_lpm)), 0.2)
    assert traj.stats.nfev < max_nfev, traj.stats
    assert traj.stats.rejected < max_rejected, traj.stats


def test_chunked_integration_equals_one_call():
    model = ValveModel(ValveParams(mass=0.0105))
    spec = constant_flow(lpm_to_si(50.0))
    one = ValveSession(model, spec)
    whole = advance(one, 0.03)
    chunked = ValveSession(model, spec)
    edges = np.cumsum(np.random.default_rng(4).uniform(1e-4, 2e-3, 40))
    edges = np.append(edges[edges < 0.03], 0.03)
    parts = [advance(chunked, t) for t in edges]
    t = np.concatenate([p.t for p in parts])
    y = np.concatenate([p.y for p in parts])
    np.testing.assert_array_equal(t, whole.t)
    np.testing.assert_array_equal(y, whole.y)
    assert one.stats == chunked.stats


def test_sine_flow_with_negative_half_waves_stays_finite():
    model = ValveModel()
    traj = simulate_rodas(model, sine_flow(lpm_to_si(40.0), 8.0), 0.25, rate_hz=2000.0)
    assert np.isfinite(traj.y).all()
    assert traj.q.min() < 0 < traj.q.max()
    assert traj.x[traj.p < -1e6].max() <= 1e-7          # seated (closing bounce < 0.1 um)


def test_failure_is_a_status_not_a_nan():
    session = ValveSession(ValveModel(), constant_flow(lpm_to_si(50.0)))
    chunk = advance(session, 0.01, max_steps=50)
    assert chunk.status == Status.MAX_STEPS and 'max_steps' in chunk.status.message
    assert np.isfinite(chunk.y).all() and chunk.t.size < 201
    with pytest.raises(IntegrationError, match='max_steps'):
        advance(session, 0.01, max_steps=5, throw=True)


def test_bad_session_arguments_are_refused():
    model = ValveModel()
    with pytest.raises(ValueError, match='y0'):
        ValveSession(model, 1e-4, y0=(0.0, np.inf, 0.0))
    with pytest.raises(ValueError, match='rtol'):
        ValveSession(model, 1e-4, rtol=0.5)
    with pytest.raises(ValueError, match='atol'):
        ValveSession(model, 1e-4, atol=(1e-10, -1.0, 0.1))


def test_a_delayed_step_profile_reproduces_the_shifted_step_response():
    """Flow stepped on at 5 ms from rest = the t = 0 step response, 5 ms later."""
    from valve_twin.core.profiles import build_profile
    model = ValveModel()
    q = lpm_to_si(50.0)
    delayed = simulate_rodas(model, build_profile('step', q0=0.0, q1=q, t_step=0.005), 0.02)
    direct = simulate_rodas(model, constant_flow(q), 0.015)
    shift = 100                                          # samples in 5 ms at 20 kHz
    assert np.max(np.abs(delayed.x[:shift])) < 1e-9      # seated before the step
    err = np.max(np.abs(delayed.x[shift:] - direct.x)) / model.params.stroke
    assert err < 1e-4, err
    assert delayed.t_first_stop == pytest.approx(direct.t_first_stop + 0.005, abs=2e-6)


def test_a_new_flow_command_applies_from_the_next_sample():
    model = ValveModel()
    session = ValveSession(model, constant_flow(lpm_to_si(8.0)))
    first = advance(session, 0.01)
    assert session.t > first.t[-1] or session.t == first.t[-1]
    session.set_flow(constant_flow(lpm_to_si(50.0)))
    second = advance(session, 0.02)
    assert second.t[0] == pytest.approx(first.t[-1] + 5e-5)    # no sample lost or repeated
    assert np.all(second.q == lpm_to_si(50.0)) and np.all(first.q == lpm_to_si(8.0))
    # the same as a run that starts from the last sample of the first chunk
    fresh = ValveSession(model, constant_flow(lpm_to_si(50.0)), y0=first.y[-1],
                         t0=first.t[-1])
    ref = advance(fresh, 0.02)
    np.testing.assert_allclose(second.y[:, 0], ref.y[1:, 0], atol=1e-5 * ValveParams.lift_max)
    assert second.y[-1, 2] > first.y[-1, 2]                      # more flow, more pressure


def test_a_collapsed_step_size_is_recovered_once_then_reported():
    """The recovery path: a step below the time resolution restarts from the region's
    step size (seen in the live graph at a grazing contact) instead of failing at once."""
    from valve_twin.integrate import driver as drv
    session = ValveSession(ValveModel(), constant_flow(lpm_to_si(50.0)))
    advance(session, 0.01)
    session.fs[drv.F_H] = 1e-20
    session.fs[drv.F_EVENT_RETRY] = 1.0
    # past the end of the last step, which may overshoot 0.01 by far once pinned
    t_end = session.fs[drv.F_T] + 0.01
    chunk = advance(session, t_end)
    assert chunk.status == Status.SUCCESS and session.stats['recoveries'] == 1
    assert t_end - 5e-5 < chunk.t[-1] <= t_end          # up to the last 20 kHz sample
