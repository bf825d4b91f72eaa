"""The discharge law against the chaos label: the seat-strike count and one cell."""

from __future__ import annotations

import numpy as np

from valve_twin.studies.discharge_chaos import classify_cell, seat_strikes


def test_seat_strikes_count_the_minima_that_reach_the_seat():
    t = np.linspace(0.0, 1.0, 20001)
    x = 1e-5 * (1.0 + np.cos(2 * np.pi * 10 * t))       # 10 minima, each at 0 m
    x[t > 0.5] += 1e-6                                   # the last 5 lift off by 1 um
    minima, strikes = seat_strikes(x[1:-1])
    assert minima == 10 and strikes == 5


def test_the_tanh_law_orders_the_30n_orbit_at_10_lpm():
    row = classify_cell(30.0, 10.0, 'tanh', duration=0.1)
    assert row['class'] == 'unstable' and row['motion'] == 'periodic'
    assert abs(row['lambda_1_per_cycle']) < 0.02            # -2e-3 at 0.1 s, 7e-4 at 1 s
    assert 1900 < row['dominant_hz'] < 2150                # 2032 Hz
    assert row['seat_strike_share'] > 0.1                  # the orbit impacts the seat


def test_the_constant_law_leaves_the_same_cell_chaotic():
    row = classify_cell(30.0, 10.0, 'constant', duration=0.06)
    assert row['class'] == 'unstable' and row['motion'] == 'chaotic'
    assert row['lambda_1_per_cycle'] > 0.3                 # ~1 e-fold per period
