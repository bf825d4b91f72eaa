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
    assert steps == 30
    whole = MarginTable.compute(params, n=30)
    assert np.array_equal(table.growth, whole.growth) and table.unstable == whole.unstable


def test_a_valve_stable_everywhere_has_an_infinite_margin():
    table = MarginTable.compute(ValveParams(), n=40)
    m = table.at(100 * LPM)
    assert table.unstable == [] and math.isinf(m.distance) and m.nearest is None
    assert m.growth_rate < 0 and m.damping_ratio > 0
