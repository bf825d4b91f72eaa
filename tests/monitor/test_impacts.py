"""Impact counting with a Schmitt trigger."""

from __future__ import annotations

import numpy as np
import pytest

from valve_twin.contract import OUTPUT_RATE_HZ
from valve_twin.core.params import ValveParams
from valve_twin.monitor.impacts import ImpactCounter

X2 = ValveParams.lift_max           # the baseline stroke [m]


def bouncing(n_cycles=20, f_hz=500.0, rate=OUTPUT_RATE_HZ):
    t = np.arange(int(n_cycles / f_hz * rate)) / rate
    x = 0.5 * X2 * (1 - np.cos(2 * np.pi * f_hz * t))      # seat -> upper stop -> seat
    return t, x


def test_full_stroke_chatter_counts_two_impacts_per_cycle():
    t, x = bouncing()
    counter = ImpactCounter(0.0, X2, 0.002, 0.005)
    hits = counter.push(t, x)
    # starts seated (no impact), then 20 upper-stop and 19 seat contacts
    assert hits.size == 39
    assert counter.total == 39


def test_ringing_inside_the_band_counts_once():
    t = np.arange(400) / OUTPUT_RATE_HZ
    x = np.full_like(t, 0.5 * X2)
    x[100:300] = X2 - 1e-6 * (1 + np.sin(2 * np.pi * 5000 * t[100:300]))   # ringing at stop
    counter = ImpactCounter(0.0, X2, 0.002, 0.005)
    assert counter.push(t, x).size == 1


def test_blocks_give_the_same_impacts_as_one_pass():
    t, x = bouncing(n_cycles=13, f_hz=743.0)
    one = ImpactCounter(0.0, X2, 0.002, 0.005).push(t, x)
    chunked = ImpactCounter(0.0, X2, 0.002, 0.005)
    parts = [chunked.push(tp, xp) for tp, xp in zip(np.array_split(t, 17),
                                                    np.array_split(x, 17), strict=True)]
    np.testing.assert_array_equal(np.concatenate(parts), one)


def test_small_oscillation_away_from_the_stops_has_no_impacts():
    t = np.arange(4000) / OUTPUT_RATE_HZ
    x = 0.5 * X2 + 0.1 * X2 * np.sin(2 * np.pi * 800 * t)
    assert ImpactCounter(0.0, X2, 0.002, 0.005).push(t, x).size == 0


STROKE = 1e-3                # a round stroke [m] for exact band edges
ENTER, LEAVE = 0.002 * STROKE, 0.005 * STROKE


def at_top(*distances):
    """Samples 0.5 s apart at these distances [m] below the upper stop, from mid-lift."""
    x = np.array([0.5 * STROKE, *[STROKE - d for d in distances]])
    return np.arange(x.size) * 0.5, x


def at_seat(*distances):
    """Samples 0.5 s apart at these distances [m] above the seat, from mid-lift."""
    x = np.array([0.5 * STROKE, *distances])
    return np.arange(x.size) * 0.5, x


def test_contact_starts_at_the_contact_band_edge_not_before():
    t, x = at_top(1.01 * ENTER)                         # just outside the band
    assert ImpactCounter(0.0, STROKE, 0.002, 0.005).push(t, x).size == 0
    t, x = at_top(0.99 * ENTER)                         # just inside
    np.testing.assert_array_equal(ImpactCounter(0.0, STROKE, 0.002, 0.005).push(t, x), [0.5])
    t, x = at_seat(1.01 * ENTER)
    assert ImpactCounter(0.0, STROKE, 0.002, 0.005).push(t, x).size == 0
    t, x = at_seat(0.99 * ENTER)
    np.testing.assert_array_equal(ImpactCounter(0.0, STROKE, 0.002, 0.005).push(t, x), [0.5])


def test_a_new_impact_needs_the_release_band_left_first():
    # hysteresis: back into contact after leaving the contact band but not the release band
    t, x = at_top(0.0, 0.99 * LEAVE, 0.0)
    counter = ImpactCounter(0.0, STROKE, 0.002, 0.005)
    assert counter.push(t, x).size == 1
    # beyond the release band, the next contact is a new impact
    t, x = at_top(0.0, 1.01 * LEAVE, 0.0)
    counter = ImpactCounter(0.0, STROKE, 0.002, 0.005)
    np.testing.assert_array_equal(counter.push(t, x), [0.5, 1.5])
    assert counter.total == 2
    t, x = at_seat(0.0, 0.99 * LEAVE, 0.0)
    assert ImpactCounter(0.0, STROKE, 0.002, 0.005).push(t, x).size == 1
    t, x = at_seat(0.0, 1.01 * LEAVE, 0.0)
    np.testing.assert_array_equal(ImpactCounter(0.0, STROKE, 0.002, 0.005).push(t, x),
                                  [0.5, 1.5])


def test_the_valve_starts_seated_and_off_the_upper_stop():
    # a first sample on the seat is no impact; a first sample at the upper stop is one
    counter = ImpactCounter(0.0, STROKE, 0.002, 0.005)
    assert counter.push([0.0, 1e-5], [0.0, 0.0]).size == 0
    counter = ImpactCounter(0.0, STROKE, 0.002, 0.005)
    np.testing.assert_array_equal(counter.push([0.0, 1e-5], [STROKE, STROKE]), [0.0])


def test_contact_state_carries_over_between_blocks():
    counter = ImpactCounter(0.0, STROKE, 0.002, 0.005)
    assert counter.push([0.0], [STROKE]).size == 1
    assert counter.push([1e-5], [STROKE - 0.99 * LEAVE]).size == 0   # still in contact
    assert counter.push([2e-5], [STROKE]).size == 0
    assert counter.push(np.empty(0), np.empty(0)).size == 0       # an empty block keeps it
    assert counter.push([3e-5], [STROKE]).size == 0
    assert counter.total == 1


def test_impacts_come_back_in_time_order_from_both_stops():
    counter = ImpactCounter(1e-4, 1e-4 + STROKE, 0.002, 0.005)
    x = 1e-4 + np.array([0.5, 1.0, 0.5, 0.0, 0.5, 1.0]) * STROKE
    np.testing.assert_array_equal(counter.push(np.arange(6.0), x), [1.0, 3.0, 5.0])


@pytest.mark.parametrize('x_2', [0.0, -1e-3])
def test_a_stroke_that_is_not_positive_is_refused_with_its_value(x_2):
    with pytest.raises(ValueError, match=rf'x_2 - x_1 = {x_2} m must be positive'):
        ImpactCounter(0.0, x_2, 0.002, 0.005)


def test_band_edges_count_exactly_on_a_stroke_off_zero():
    """Stops at 1 m and 2 m, bands 1/4 and 3/8 of the stroke: every edge is binary-exact."""
    def hits(*xs):
        counter = ImpactCounter(1.0, 2.0, 0.25, 0.375)
        return counter.push(np.arange(len(xs) + 1.0), np.array([1.5, *xs])).size
    assert hits(1.25) == 1 and hits(1.2500001) == 0            # seat: x <= x_1 + 0.25
    assert hits(1.75) == 1 and hits(1.7499999) == 0            # top: x >= x_2 - 0.25
    # leaving: exactly at the release edge counts as left
    assert hits(1.0, 1.375, 1.0) == 2 and hits(1.0, 1.3749999, 1.0) == 1
    assert hits(2.0, 1.625, 2.0) == 2 and hits(2.0, 1.6250001, 2.0) == 1
