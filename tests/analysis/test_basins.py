"""Basins of attraction of the heavy poppet over start-up states (x0, v = 0, p0)."""

from __future__ import annotations

import numpy as np
import pytest

from valve_twin.analysis.basins import basin_map, CHATTER, classify_run, run_class, SETTLED
from valve_twin.analysis.bifurcation import equilibrium_branch
from valve_twin.core.model import lpm_to_si, ValveModel
from valve_twin.core.params import ValveParams
from valve_twin.studies.case_metrics import run_case

HEAVY = 0.0305       # [kg]


@pytest.mark.parametrize('overrides, q_lpm, expected', [
    ({'mass': HEAVY}, 100.0, 'unstable'),
    ({}, 10.0, 'stable'),
    ({'pretension': 30.0}, 40.0, 'unstable'),
])
def test_classes_from_rest_agree_with_the_stability_maps(overrides, q_lpm, expected):
    model = ValveModel(ValveParams().replace(**overrides))
    ours = run_class(model, lpm_to_si(q_lpm), (0.0, 0.0, 0.0), 0.1)
    assert ours == run_case(overrides, q_lpm, duration=0.1)['class'] == expected


def test_classify_run_on_synthetic_lifts():
    t = np.linspace(0.0, 0.1, 2001)
    stroke, x2 = 1.7e-3, 1.7e-3
    moving = 0.85e-3 + 0.8e-3 * np.sin(2 * np.pi * 600 * t)
    assert classify_run(t, moving, 0.1, stroke, x2) == 'unstable'
    decaying = 0.85e-3 + 0.8e-3 * np.exp(-200 * t) * np.sin(2 * np.pi * 600 * t)
    assert classify_run(t, decaying, 0.1, stroke, x2) == 'stable'


def test_heavy_poppet_chatters_only_from_near_the_seat_at_100_lpm():
    """At 100 L/min the 0.0305 kg poppet chatters when started seated or within some
    20 um of the seat, whatever the pressure, and settles when started farther open."""
    model = ValveModel(ValveParams().replace(mass=HEAVY))
    x0 = np.array([0.0, 1e-5, 1e-4, 0.85e-3])
    p0 = np.array([0.0, 5e4])
    b = basin_map(model, 100.0, x0, p0, duration=0.1)
    assert b.classes.shape == (2, 4)
    assert np.all(b.classes[:, :2] == CHATTER)
    assert np.all(b.classes[:, 2:] == SETTLED)
    assert b.chatter_fraction == pytest.approx(0.5)
    assert set(b.labels.ravel()) <= {'unstable', 'stable', 'transient_chatter'}


def test_no_start_up_state_chatters_at_50_lpm():
    model = ValveModel(ValveParams().replace(mass=HEAVY))
    b = basin_map(model, 50.0, [0.0, 0.85e-3], [0.0, 5e4], duration=0.1)
    assert b.chatter_fraction == 0.0
    eq = equilibrium_branch(model.params, [lpm_to_si(50.0)]).y(0)
    assert eq[0] >= model.params.lift_max                  # pinned on the upper stop


def test_over_lift_and_velocity_a_fast_start_chatters_at_75_lpm():
    """0.0305 kg at 75 L/min (pressure at the equilibrium's): at rest anywhere in the
    stroke it settles, thrown at 3 m/s either way it chatters; the pressure axis is
    forgotten within microseconds, the velocity axis is not."""
    model = ValveModel(ValveParams().replace(mass=HEAVY))
    q = lpm_to_si(75.0)
    p_eq = equilibrium_branch(model.params, [q]).y(0)[2]
    b = basin_map(model, 75.0, [0.4e-3, 1.2e-3], [-3.0, 0.0, 3.0], axis='v', fixed=p_eq,
                  duration=0.1)
    assert b.state(0, 1) == (1.2e-3, -3.0, p_eq)
    assert np.all(b.classes[[0, 2], :] == CHATTER)
    assert np.all(b.classes[1, :] == SETTLED)
    with pytest.raises(ValueError, match='axis'):
        basin_map(model, 75.0, [0.0], [0.0], axis='x')
