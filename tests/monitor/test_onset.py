"""The onset measures on synthetic lift traces whose answer is known by construction."""

from __future__ import annotations

import numpy as np
import pytest

from valve_twin.monitor.onset import chatter_onset, episode_start, sustained_onset

RATE = 20000.0
STROKE = 1e-3              # [m]
LEVEL = 0.01               # of the stroke
HP = 300.0                 # [Hz]


def _trace(amplitude, duration=0.1, f=2000.0):
    """(t, x): a slow quasi-static lift plus a 2 kHz oscillation of peak-to-peak
    2 * amplitude(t) [m]."""
    t = np.arange(int(duration * RATE)) / RATE
    return t, 0.4 * STROKE + 0.1 * STROKE * t / duration + amplitude(t) * np.sin(2 * np.pi * f * t)


def test_an_oscillation_switched_on_is_found_where_it_starts():
    t, x = _trace(lambda t: np.where(t >= 0.04, 0.05 * STROKE, 0.0))
    for onset in (chatter_onset(t, x, STROKE, 0.0, LEVEL, HP),
                  sustained_onset(t, x, STROKE, LEVEL, HP, 0.01, 0.8),
                  episode_start(t, x, STROKE, LEVEL, HP, 0.07)):
        assert onset == pytest.approx(0.04, abs=2e-3)


def test_a_quasi_static_lift_and_a_small_ripple_are_no_onset():
    t, x = _trace(lambda t: np.full_like(t, 0.002 * STROKE))      # p2p 0.4 % of the stroke
    assert chatter_onset(t, x, STROKE, 0.0, LEVEL, HP) is None
    assert sustained_onset(t, x, STROKE, LEVEL, HP, 0.01, 0.8) is None
    assert episode_start(t, x, STROKE, LEVEL, HP, 0.09) is None


def test_ringing_that_dies_away_is_not_sustained():
    t, x = _trace(lambda t: 0.05 * STROKE * np.exp(-t / 0.02))     # decays 5 e-folds
    assert sustained_onset(t, x, STROKE, LEVEL, HP, 0.01, 0.8) is None
    t, x = _trace(lambda t: 0.05 * STROKE * np.exp(t / 0.05))      # grows: sustained
    assert sustained_onset(t, x, STROKE, LEVEL, HP, 0.01, 0.8) == pytest.approx(0.0, abs=3e-3)


def test_an_oscillation_shorter_than_persist_at_the_end_does_not_count():
    t, x = _trace(lambda t: np.where(t >= 0.095, 0.05 * STROKE, 0.0))
    assert sustained_onset(t, x, STROKE, LEVEL, HP, 0.01, 0.8) is None
    assert sustained_onset(t, x, STROKE, LEVEL, HP, 0.001, 0.8) == pytest.approx(0.095, abs=2e-3)


def test_the_episode_an_alarm_flags_is_the_last_one_before_it():
    bursts = lambda t: np.where((t >= 0.01) & (t < 0.03) | (t >= 0.06), 0.05 * STROKE, 0.0)  # noqa: E731
    t, x = _trace(bursts)
    assert episode_start(t, x, STROKE, LEVEL, HP, 0.02) == pytest.approx(0.01, abs=2e-3)
    assert episode_start(t, x, STROKE, LEVEL, HP, 0.08) == pytest.approx(0.06, abs=2e-3)
    # over the whole run only the burst that lasts to the end is chatter
    assert chatter_onset(t, x, STROKE, 0.0, LEVEL, HP) == pytest.approx(0.06, abs=2e-3)
