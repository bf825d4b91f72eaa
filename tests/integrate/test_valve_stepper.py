"""The valve stepper's choice between exprb43, DOPRI5 and RODAS4."""

from __future__ import annotations

import numpy as np
import pytest

from valve_twin.core import compiled
from valve_twin.core.flow_input import constant_flow
from valve_twin.core.model import lpm_to_si, ValveModel
from valve_twin.core.params import ValveParams
from valve_twin.integrate import dopri5, rodas4, valve_exprb
from valve_twin.integrate.dense import N_ROWS
from valve_twin.integrate.session import simulate_rodas
from valve_twin.integrate.valve_stepper import (spectral_radius_bound, STABILITY, SWITCH_BAND,
                                               valve_step, within_explicit_limit)
from valve_twin.integrate.valve_system import valve_dfdt, valve_jac, valve_rhs

MODEL = ValveModel()
X2 = MODEL.params.lift_max
ATOL = np.array([1e-10, 1e-6, 0.1])
# what each method reports: (order, evaluations of f, LU factorisations)
METHODS = {(dopri5.ORDER, dopri5.N_FEV_PER_STEP, 0): 'dopri5',
           (rodas4.ORDER, rodas4.N_FEV_PER_STEP, 1): 'rodas4',
           (valve_exprb.ORDER, valve_exprb.N_FEV_PER_STEP, 0): 'exprb'}


def _step(y, h, q_lpm=500.0, model=MODEL):
    """(the method used, step size taken) for one valve step."""
    y1, dense = np.zeros(3), np.zeros((N_ROWS, 3))
    err, order, n_fev, n_lu, h_taken, _ = valve_step(
        valve_rhs, valve_jac, valve_dfdt, (model.pv, constant_flow(lpm_to_si(q_lpm))),
        0.0, np.array(y), h, 1e-6, ATOL, y1, dense, rodas4.workspace(3))
    assert np.isfinite(err) and np.isfinite(y1).all()
    return METHODS[order, n_fev, n_lu], h_taken


def _order(y, h, q_lpm=500.0, model=MODEL):
    method, h_taken = _step(y, h, q_lpm, model)
    assert h_taken == h
    return method


def test_the_explicit_limit_bounds_the_true_spectral_radius():
    """Never explicit where h |lambda| exceeds the stability limit; always where even
    four times the true radius is inside it (Fujiwara's bound over-estimates the radius
    1.0-3.7x over these states, median 1.6x)."""
    rng = np.random.default_rng(3)
    for _ in range(2000):
        x = rng.uniform(-1e-6, X2 + 1e-6)
        y = np.array([x, rng.normal(0.0, 10.0), rng.uniform(-5e6, 2e7)])
        j = compiled.jacobian(y, MODEL.pv)
        rho = np.abs(np.linalg.eigvals(j)).max()
        for h in 10.0 ** rng.uniform(-9, -3, 3):
            inside = within_explicit_limit(h, j[1, 0], j[1, 1], j[1, 2], j[2, 0], j[2, 2])
            if h * rho > STABILITY:
                assert not inside, (y, h, h * rho)
            if 4.0 * h * rho <= STABILITY:
                assert inside, (y, h, h * rho)


def test_explicit_in_flight_implicit_where_stiff():
    flight = (8e-4, 5.0, 2.0e6)
    assert _order(flight, 1e-6) == 'dopri5'
    assert _order(flight, 1e-2) == 'rodas4'          # beyond the explicit limit


def test_a_step_just_beyond_the_explicit_limit_is_shortened_to_it():
    """Up to SWITCH_BAND times the limit the step is taken explicitly at the limit; beyond,
    RODAS4 takes the whole step."""
    y = np.array((8e-4, 5.0, 2.0e6))
    j = compiled.jacobian(y, MODEL.pv)
    limit = STABILITY / spectral_radius_bound(j[1, 0], j[1, 1], j[1, 2], j[2, 0], j[2, 2])
    assert _step(y, 0.9 * limit) == ('dopri5', 0.9 * limit)
    order, h_taken = _step(y, 0.9 * SWITCH_BAND * limit)
    assert order == 'dopri5' and h_taken == pytest.approx(limit, rel=1e-12)
    assert _step(y, 1.1 * SWITCH_BAND * limit) == ('rodas4', 1.1 * SWITCH_BAND * limit)


def test_on_a_stop_exponential_while_the_ringing_shows():
    # an impact into the upper stop, and a rebound off the seat: exprb43
    assert _order((X2 + 1e-8, 0.5, 2.0e6), 1e-9) == 'exprb'
    assert _order((-1e-7, 2.0, 3.0e6), 1e-9) == 'exprb'
    # pinned on the upper stop (ringing far below the depth): RODAS4 damps it
    acc = compiled.rhs(np.array([X2, 0.0, 2.0e6]), lpm_to_si(500.0), MODEL.pv)[1]
    depth = acc * MODEL.params.mass / MODEL.params.impact_stiffness     # x_eq - x2 [m]
    assert depth > 0.0
    assert _order((X2 + depth, 0.0, 2.0e6), 1e-6) == 'rodas4'
    # grazing the seat (no pressure: the pretension holds it, no ringing): RODAS4
    assert _order((-1e-12, 0.0, 0.0), 1e-6) == 'rodas4'


def test_without_a_contact_oscillator_explicit_only_where_the_force_pulls_off():
    """A soft stop (overdamped contact, no oscillator pair for exprb43): on a stop,
    DOPRI5 only where the net force pulls the poppet off it."""
    soft = ValveModel(ValveParams(impact_stiffness=100.0))
    x2 = soft.params.lift_max
    # upper stop, pressure pushing the poppet into it: RODAS4, however short the step
    assert _order((x2 + 1e-8, 0.5, 2.0e6), 1e-9, model=soft) == 'rodas4'
    # seat, pressure pushing the poppet open: a rebound that must lift off
    assert _order((-1e-7, 2.0, 3.0e6), 1e-9, model=soft) == 'dopri5'
    # seat, no pressure: the pretension holds it there
    assert _order((-1e-7, 2.0, 0.0), 1e-9, model=soft) == 'rodas4'


def test_full_stroke_chatter_is_explicit_in_flight_and_exponential_on_the_stops():
    """Losing the explicit path, the exponential one or their selection fails here: in
    sustained chatter no step needs an LU, and the attempts and evaluations stay far
    below those of RODAS4 alone (914 000 evaluations for this cell) or of DOPRI5 and
    RODAS4 without exprb43 (88 000 attempts, 611 000 evaluations).

    The driver's part is capped too (attempts: every call of the stepper, njev):
    - attempts 37 278 (43 975 with exprb43's quartic dense output, which held the seat
      contacts to omega h ~ 0.75, and its steps redone at every crossing);
    - rejections: 4 016; 6 626 without the step sizes remembered per transition (an
      up-flight's first step is not a down-flight's) and the controller's `forget` on
      entering a piece;
    - redone steps (attempts - steps - rejections): 7; 2 648 when the exprb43 steps that
      leave a stop were redone to end there instead of being cut on their sextic, 5 294
      when the DOPRI5 steps were redone too."""
    traj = simulate_rodas(ValveModel(ValveParams(mass=0.0105)),
                          constant_flow(lpm_to_si(500.0)), 0.2)
    st = traj.stats
    attempts = st.njev
    assert st.nlu < 0.1 * attempts, st
    assert attempts < 42_000, st
    assert st.nfev < 260_000, st
    assert st.rejected < 5_000, st
    assert attempts - st.steps - st.rejected < 500, st


@pytest.mark.parametrize('mass, q_lpm', [(0.0105, 100.0), (0.0205, 50.0)])
def test_micro_bounce_lift_offs_stay_within_the_target_of_the_reference(mass, q_lpm):
    """Heavy poppets settling through micro-bounces at the stops: within 1e-5 of the
    stroke of a run at rtol 1e-10 over 0.2 s (1.3e-6 and 6.4e-6). Cutting the exprb43
    steps that leave a stop anywhere on their sextic, instead of from theta = 1/4 on,
    moves them to 1.5e-5 and 1.9e-5: early in a long step the continuous solution is
    less accurate than a step to there."""
    model = ValveModel(ValveParams(mass=mass))
    spec = constant_flow(lpm_to_si(q_lpm))
    ours = simulate_rodas(model, spec, 0.2)
    ref = simulate_rodas(model, spec, 0.2, rtol=1e-10, atol=np.array([1e-14, 1e-10, 1e-5]))
    err = np.max(np.abs(ours.x - ref.x)) / model.params.stroke
    assert err < 1e-5, err
