"""The stability margin of an operating point, against the Hopf points it must agree with."""

import math

import numpy as np
import pytest

from valve_twin.analysis.bifurcation import hopf_points
from valve_twin.analysis.margin import MarginTable, unstable_ranges
from valve_twin.core.params import LPM, ValveParams


def test_unstable_ranges_edges_are_the_zero_crossings():
    q = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    g = np.array([-1.0, 1.0, 3.0, -1.0, 2.0])
    assert unstable_ranges(q, g) == [(1.5, 3.75), (pytest.approx(4 + 1 / 3), 5.0)]
    assert unstable_ranges(q, -np.ones(5)) == []


@pytest.fixture(scope='module')
def pretension_30():
    params = ValveParams().replace(pretension=30.0)
    return params, MarginTable.compute(params, n=80)


def test_margin_edge_is_the_hopf_point_and_distances_follow_it(pretension_30):
    params, table = pretension_30
    (hopf,) = [h for h in hopf_points(params, 20 * LPM, 100 * LPM)]
    edges = [e for r in table.unstable for e in r]
    assert min(abs(e - hopf.q) for e in edges) < 0.02 * hopf.q
    above = table.at(hopf.q + 20 * LPM)
    assert above.growth_rate < 0 and above.distance == pytest.approx(20 * LPM, rel=0.05)
    inside = table.at(hopf.q - 5 * LPM)
    assert inside.growth_rate > 0 and inside.distance == 0.0
    assert inside.frequency_hz == pytest.approx(hopf.frequency_hz, rel=0.1)


def test_the_builder_in_small_steps_gives_the_same_table():
    from valve_twin.analysis.margin import MarginBuilder
    params = ValveParams().replace(pretension=30.0)
    builder, table, steps = MarginBuilder(params, n=30), None, 0
    while table is None:
        table, steps = builder.step(0.0), steps + 1
        if steps <= 30:
            assert len(builder.rows) == steps           # one flow a call, then the ramps
    assert steps > 30 + 2                               # in pieces too
    whole = MarginTable.compute(params, n=30)
    assert np.array_equal(table.growth, whole.growth) and table.unstable == whole.unstable
    assert table.bistable == whole.bistable


def test_the_heavy_poppets_bistable_range_is_found_and_a_hopf_point_is_not_one(
        pretension_30):
    """m = 20.5 g: stepped from rest to 100 L/min it chatters, from an open valve it does
    not (bench/chatter_validation.py), with a stable equilibrium at both: bistable there;
    at 40 L/min it settles whatever the start. A supercritical Hopf point is no bistable
    range, though a falling ramp lags it."""
    heavy = MarginTable.compute(ValveParams().replace(mass=0.0205), n=40)
    assert heavy.at(100 * LPM).bistable and heavy.at(100 * LPM).growth_rate < 0
    assert not heavy.at(40 * LPM).bistable
    assert 60 * LPM < heavy.bistable[0] < 90 * LPM
    assert pretension_30[1].bistable is None
    assert MarginTable.compute(ValveParams(), n=40).bistable is None


def test_a_valve_stable_everywhere_has_an_infinite_margin():
    table = MarginTable.compute(ValveParams(), n=40)
    m = table.at(100 * LPM)
    assert table.unstable == [] and math.isinf(m.distance) and m.nearest is None
    assert m.growth_rate < 0 and m.damping_ratio > 0
