"""Periodic orbits by shooting and their Floquet multipliers, against independent checks.

The Hopf cycle of the pretensioned valve (F0 = 30 N, supercritical Hopf point at
53.59 L/min, the cycle lives below it) and the heavy poppet's chatter cycle (0.0305 kg at
100 L/min, seat to upper stop) are located by Newton shooting; their multipliers are
checked against the linearisation at the Hopf point (normal form), a finite-difference
monodromy of plain integrations, and their periods against the spectrum of a long run.
"""

from __future__ import annotations

import numpy as np
import pytest

from valve_twin.analysis import equilibrium_branch, hopf_points
from valve_twin.analysis.floquet import (family_crossings, find_periodic_orbit, flow_map,
                                         guess_from_run, monodromy_by_differences,
                                         orbit_family, orbit_from_run)
from valve_twin.chaos.spectra import summarize
from valve_twin.core.flow_input import constant_flow
from valve_twin.core.model import lpm_to_si, si_to_lpm, ValveModel
from valve_twin.core.params import ValveParams
from valve_twin.integrate.valve_tangent import valve_scale


@pytest.fixture(scope='module')
def hopf_cycle():
    """The F0 = 30 N cycle at 0.95 q_H, the equilibrium's eigenvalues there, the Hopf point."""
    params = ValveParams().replace(pretension=30.0)
    (hopf,) = hopf_points(params, lpm_to_si(30.0), lpm_to_si(80.0), n_flows=11)
    q = 0.95 * hopf.q
    model = ValveModel(params)
    eq = equilibrium_branch(params, [q]).y(0)
    start = eq * np.array([1.05, 1.0, 1.0])
    orbit = orbit_from_run(model, q, start, 0.06)
    eig = np.linalg.eigvals(model.jacobian(eq, q))
    return model, orbit, eig, hopf


@pytest.fixture(scope='module')
def chatter_cycle():
    """The 0.0305 kg poppet's chatter cycle at 100 L/min, shot through mid-stroke."""
    params = ValveParams().replace(mass=0.0305)
    model = ValveModel(params)
    q = lpm_to_si(100.0)
    orbit = orbit_from_run(model, q, (0.0, 0.0, 0.0), 0.2, level=0.5 * params.stroke)
    return model, orbit


def test_hopf_cycle_closes_with_a_trivial_multiplier_and_is_stable(hopf_cycle):
    model, orbit, _, hopf = hopf_cycle
    assert orbit.closure < 1e-9
    assert abs(orbit.trivial_multiplier - 1.0) < 1e-4
    assert orbit.stable
    assert np.all(np.abs(orbit.nontrivial_multipliers) < 0.95)
    assert orbit.period == pytest.approx(1.0 / hopf.frequency_hz, rel=0.03)
    assert not orbit.touches_seat and not orbit.touches_upper
    # a plain integration (no variational equations) over one period closes too
    y_t = _plain_end(model, orbit.q, orbit.y0, orbit.period)
    assert np.linalg.norm((y_t - orbit.y0) / valve_scale(model)) < 1e-7


def _plain_end(model, q, y0, period):
    from valve_twin.integrate.session import simulate_rodas
    traj = simulate_rodas(model, constant_flow(q), period, y0=tuple(y0),
                          rate_hz=1.0 / period, rtol=1e-10)
    return traj.y[-1]


def test_hopf_cycle_multipliers_follow_the_linearisation(hopf_cycle):
    """Normal form of a supercritical Hopf point: the amplitude direction contracts at
    -2 Re lambda of the (unstable) equilibrium's pair, the third direction at its real
    eigenvalue, both over one period."""
    _, orbit, eig, _ = hopf_cycle
    sigma = eig[np.argmax(eig.real)].real
    real_eig = eig[np.argmin(eig.real)].real
    assert sigma > 0
    radial, fast = orbit.nontrivial_multipliers
    assert abs(radial.imag) < 1e-9 and abs(fast.imag) < 1e-9
    assert radial.real == pytest.approx(np.exp(-2.0 * sigma * orbit.period), rel=0.02)
    assert np.log(abs(fast)) / orbit.period == pytest.approx(real_eig, rel=0.1)


def test_hopf_cycle_period_matches_the_spectrum_of_a_long_run(hopf_cycle):
    from valve_twin.integrate.session import simulate_rodas
    model, orbit, _, _ = hopf_cycle
    rate = 200_000.0
    traj = simulate_rodas(model, constant_flow(orbit.q), 0.1, y0=tuple(orbit.y0),
                          rate_hz=rate)
    summary = summarize(traj.x, rate, segment=16384)
    assert summary.dominant_hz == pytest.approx(orbit.frequency_hz, rel=0.005)
    assert summary.peak_fraction > 0.8


def test_variational_monodromy_matches_finite_differences_on_the_hopf_cycle(hopf_cycle):
    model, orbit, _, _ = hopf_cycle
    fd = monodromy_by_differences(model, orbit.q, orbit.y0, orbit.period)
    scale = valve_scale(model)
    scaled = (orbit.monodromy - fd) * scale[None, :] / scale[:, None]
    assert np.abs(scaled).max() < 1e-4 * np.abs(orbit.monodromy * scale[None, :]
                                                / scale[:, None]).max()


def test_chatter_cycle_strikes_both_stops_and_its_multipliers_survive_the_impacts(
        chatter_cycle):
    """The penalty contact keeps the field continuous: the variational multipliers of a
    cycle through both stops agree with a finite-difference monodromy."""
    model, orbit = chatter_cycle
    assert orbit.closure < 1e-9
    assert orbit.touches_seat and orbit.touches_upper
    assert orbit.frequency_hz == pytest.approx(645.0, rel=0.01)
    assert abs(orbit.trivial_multiplier - 1.0) < 1e-4
    assert orbit.stable
    fd = np.linalg.eigvals(monodromy_by_differences(model, orbit.q, orbit.y0, orbit.period))
    fd = fd[np.argsort(-np.abs(fd))]
    assert np.abs(fd - orbit.multipliers).max() < 1e-3
    lead = orbit.nontrivial_multipliers[0]
    assert lead.real < 0 and abs(lead.imag) < 1e-9      # a flip-type contraction
    assert -0.3 < lead.real < -0.05


def test_chatter_orbit_closes_under_the_variational_flow_across_both_stops(chatter_cycle):
    """Shot through mid-stroke (its lift maxima lie in contact with the upper stop), the
    orbit's point maps onto itself and its lift range spans both stops."""
    model, orbit = chatter_cycle
    y_t, _, x_lo, x_hi = flow_map(model, orbit.q, orbit.y0, orbit.period)
    assert np.linalg.norm((y_t - orbit.y0) / valve_scale(model)) < 1e-8
    assert x_lo < model.params.lift_min < model.params.lift_max < x_hi
    assert orbit.y0[0] == pytest.approx(0.5 * model.params.stroke)


def test_shooting_rejects_an_unknown_section_and_a_run_without_a_cycle():
    model = ValveModel()
    with pytest.raises(ValueError, match='section'):
        find_periodic_orbit(model, lpm_to_si(10.0), (1e-4, 0.0, 5e3), 1e-3, section='v')
    eq = equilibrium_branch(model.params, [lpm_to_si(10.0)]).y(0)
    with pytest.raises(ValueError, match='crossings'):
        guess_from_run(model, lpm_to_si(10.0), eq, 0.01)


@pytest.fixture(scope='module')
def grazing_family():
    """The F0 = 30 N period-1 family continued from 37.5 down to 35 L/min."""
    params = ValveParams().replace(pretension=30.0)
    model = ValveModel(params)
    q0 = lpm_to_si(37.5)
    start = equilibrium_branch(params, [q0]).y(0) * np.array([1.05, 1.0, 1.0])
    first = orbit_from_run(model, q0, start, 0.08)
    return model, orbit_family(model, lpm_to_si(np.arange(37.25, 34.9, -0.25)), first)


def _lowest_lift(model, q, y0, duration=0.06, rate=2e6):
    from valve_twin.integrate.session import simulate_rodas
    traj = simulate_rodas(model, constant_flow(q), duration, y0=tuple(y0), rate_hz=rate)
    return traj.x[traj.t > duration / 2].min()


def test_the_hopf_cycle_grazes_the_seat_near_36_7_lpm(grazing_family):
    """Along the family the lowest lift reaches the seat between 36.8 and 36.2 L/min;
    the clear orbit's lowest lift is what a finely sampled long run settles to, and below
    the grazing the settled run strikes the seat. At the grazing the leading multiplier
    jumps from +0.25 to below -1 (non-smooth)."""
    model, family = grazing_family
    assert len(family) >= 8
    (q_graze,) = family_crossings(family, lambda o: o.x_min - model.params.lift_min)
    assert 36.2 < si_to_lpm(q_graze) < 36.8
    clear = [o for o in family if not o.touches_seat]
    struck = [o for o in family if o.touches_seat]
    assert clear and struck
    last_clear = clear[-1]
    assert 0.0 < last_clear.x_min < 3e-6
    assert _lowest_lift(model, last_clear.q, last_clear.y0) == pytest.approx(
        last_clear.x_min, abs=5e-8)
    assert 0.2 < last_clear.nontrivial_multipliers[0].real < 0.3
    assert struck[-1].nontrivial_multipliers[0].real < 0.0
    assert _lowest_lift(model, struck[-1].q, struck[-1].y0) < model.params.lift_min


def test_the_impacting_cycle_is_flip_unstable_just_below_the_grazing(grazing_family):
    model, family = grazing_family
    struck = [o for o in family if o.touches_seat]          # by falling flow
    assert si_to_lpm(struck[0].q) > 36.0
    assert struck[0].nontrivial_multipliers[0].real < -1.0  # unstable just past the grazing
    last = struck[-1]
    assert si_to_lpm(last.q) < 35.3
    assert -1.0 < last.nontrivial_multipliers[0].real < -0.5     # stable again by 35 L/min
    (q_flip,) = family_crossings(struck, lambda o: o.nontrivial_multipliers[0].real, -1.0)
    assert 35.5 < si_to_lpm(q_flip) < 36.2


def test_shooting_from_the_equilibrium_is_rejected():
    params = ValveParams().replace(pretension=30.0)
    model = ValveModel(params)
    q = lpm_to_si(25.0)
    eq = equilibrium_branch(params, [q]).y(0)
    with pytest.raises(RuntimeError, match='equilibrium'):
        find_periodic_orbit(model, q, eq, 4e-4)


def test_an_orbit_shot_over_two_periods_has_the_squared_multipliers():
    """0.0205 kg at 150 L/min: the period-1 chatter cycle (stable) shot with a two-period
    guess converges to the same cycle traversed twice, whose multiplier is the square."""
    params = ValveParams().replace(mass=0.0205)
    model = ValveModel(params)
    q = lpm_to_si(150.0)
    one = orbit_from_run(model, q, (0.0, 0.0, 0.0), 0.1, level=0.5 * params.stroke)
    two = orbit_from_run(model, q, (0.0, 0.0, 0.0), 0.1, level=0.5 * params.stroke,
                         crossings_per_period=2)
    assert two.period == pytest.approx(2.0 * one.period, rel=1e-8)
    mu = one.nontrivial_multipliers[0].real
    assert 0.1 < mu < 0.5
    assert two.nontrivial_multipliers[0].real == pytest.approx(mu ** 2, rel=1e-4)
