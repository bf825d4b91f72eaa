"""Brute-force bifurcation diagrams on slow flow ramps: the heavy poppet's hysteresis and
the pretensioned valve's Hopf point seen on a ramp."""

from __future__ import annotations

import numpy as np
import pytest

from valve_twin.analysis import hopf_points
from valve_twin.analysis.basins import run_class
from valve_twin.analysis.bifurcation import equilibrium_branch
from valve_twin.analysis.ramps import (bistable_range, counted_extrema, flow_ramp,
                                       hysteresis_loop, ramp_flow_spec)
from valve_twin.core.flow_input import flow_at
from valve_twin.core.model import lpm_to_si, si_to_lpm, ValveModel
from valve_twin.core.params import ValveParams


def test_counted_extrema_skip_ringing_below_the_swing():
    t = np.linspace(0.0, 1.0, 20001)
    x = np.sin(2 * np.pi * 5 * t) + 1e-4 * np.sin(2 * np.pi * 900 * t)
    t_max, x_max, t_min, x_min = counted_extrema(t, x, 1e-2)
    assert t_max.size == 5 and t_min.size == 5
    assert np.allclose(x_max, 1.0, atol=2e-4) and np.allclose(x_min, -1.0, atol=2e-4)
    assert np.allclose(t_max, 0.05 + 0.2 * np.arange(5), atol=2e-3)
    flat = 1.0 + 1e-6 * np.sin(2 * np.pi * 900 * t)     # a pinned poppet's ringing
    assert counted_extrema(t, flat, 1e-2)[0].size == 0


def test_ramp_flow_spec_holds_then_ramps():
    spec = ramp_flow_spec(1.0, 3.0, 0.5, 2.0)
    assert flow_at(0.25, spec) == pytest.approx(1.0)
    assert flow_at(1.5, spec) == pytest.approx(2.0)
    assert flow_at(3.0, spec) == pytest.approx(3.0)


@pytest.fixture(scope='module')
def heavy_loop():
    model = ValveModel(ValveParams().replace(mass=0.0205))
    return model, hysteresis_loop(model, 10.0, 300.0, 1.0)


def test_heavy_poppet_chatters_only_on_the_falling_ramp(heavy_loop):
    """Rising from its equilibrium at 10 L/min the 0.0205 kg poppet stays pinned on the
    upper stop up to 300 L/min; falling from the step at 300 L/min it chatters, full
    stroke, down to 80 L/min or so, then pins."""
    model, (up, down) = heavy_loop
    assert up.rising and not down.rising
    assert up.oscillating_range() is None
    lo, hi = (si_to_lpm(v) for v in down.oscillating_range())
    assert 60.0 < lo < 100.0 and hi > 295.0
    chatter = down.oscillating & (down.q_window > lpm_to_si(150.0))
    assert np.all((down.x_high - down.x_low)[chatter] > 0.95 * model.params.stroke)
    band = bistable_range(up, down)
    assert band is not None and band[0] == pytest.approx(lo, abs=1.0) and band[1] > 295.0


def test_both_attractors_exist_at_constant_flow_inside_the_bistable_range(heavy_loop):
    """Independent of the ramps: at 150 L/min the step from rest chatters and a start at
    the equilibrium stays there."""
    model, _ = heavy_loop
    q = lpm_to_si(150.0)
    assert run_class(model, q, (0.0, 0.0, 0.0), 0.1) == 'unstable'
    assert run_class(model, q, equilibrium_branch(model.params, [q]).y(0), 0.1) == 'stable'


def test_hopf_cycle_dies_on_a_rising_ramp_just_past_the_hopf_point_and_later_when_faster():
    params = ValveParams().replace(pretension=30.0)
    model = ValveModel(params)
    (hopf,) = hopf_points(params, lpm_to_si(30.0), lpm_to_si(80.0), n_flows=11)
    q_h = si_to_lpm(hopf.q)
    y0 = equilibrium_branch(params, [lpm_to_si(40.0)]).y(0) * np.array([1.01, 1.0, 1.0])
    ends = []
    for duration in (0.5, 2.0):
        ramp = flow_ramp(model, lpm_to_si(40.0), lpm_to_si(70.0), duration, y0=y0,
                         hold=0.05)
        lo, hi = (si_to_lpm(v) for v in ramp.oscillating_range())
        assert lo < 41.0
        ends.append(hi)
    assert q_h < ends[1] < ends[0] < q_h + 2.0


def test_flow_ramp_rejects_a_non_positive_duration():
    with pytest.raises(ValueError, match='duration'):
        flow_ramp(ValveModel(), 1e-4, 2e-4, 0.0)
