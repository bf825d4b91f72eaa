"""Impact counting with a Schmitt trigger."""

from __future__ import annotations

import numpy as np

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
