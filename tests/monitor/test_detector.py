"""The chatter detector on synthetic lift signals: thresholds, sustain, debounce, clear."""

from __future__ import annotations

import numpy as np
import pytest

from valve_twin.contract import OUTPUT_RATE_HZ
from valve_twin.core.params import ValveParams
from valve_twin.monitor.config import MonitorConfig
from valve_twin.monitor.detector import ChatterDetector

RATE = OUTPUT_RATE_HZ
X2 = ValveParams.lift_max           # the baseline stroke [m]


def feed(det, t, x, block=400):
    events = []
    for i in range(0, t.size, block):
        events += det.push(t[i:i + block], x[i:i + block])
    return events


def signal(duration, f_hz=2000.0, amp=0.1, mean=0.3, decay=0.0):
    t = np.arange(int(duration * RATE)) / RATE
    x = X2 * (mean + 0.5 * amp * np.exp(-decay * t) * np.sin(2 * np.pi * f_hz * t))
    return t, x


def test_a_settled_valve_raises_nothing():
    det = ChatterDetector(MonitorConfig(), 0.0, X2, RATE)
    t = np.arange(int(0.3 * RATE)) / RATE
    assert feed(det, t, np.full_like(t, 0.4 * X2)) == []
    assert not det.active and det.label == 'none'


def test_sustained_tonal_oscillation_raises_after_the_debounce():
    cfg = MonitorConfig()
    det = ChatterDetector(cfg, 0.0, X2, RATE)
    t, x = signal(0.2)
    events = feed(det, t, x)
    assert [e.active for e in events] == [True]
    # first full window at 20 ms, then set_windows evaluations one hop apart
    assert events[0].t == pytest.approx(cfg.window + (cfg.set_windows - 1) * cfg.hop)
    assert det.last.dominant_hz == pytest.approx(2000.0, rel=0.02)
    assert det.label == 'unknown'          # no exponent yet


def test_a_decaying_oscillation_is_not_chatter():
    det = ChatterDetector(MonitorConfig(), 0.0, X2, RATE)
    t, x = signal(0.3, amp=0.8, decay=40.0)     # e-folds in 25 ms, like a start-up
    assert feed(det, t, x) == []


def test_below_the_amplitude_threshold_is_not_chatter():
    det = ChatterDetector(MonitorConfig(), 0.0, X2, RATE)
    t, x = signal(0.2, amp=0.005)
    assert feed(det, t, x) == []


def test_alarm_clears_with_hysteresis_after_the_oscillation_stops():
    cfg = MonitorConfig()
    det = ChatterDetector(cfg, 0.0, X2, RATE)
    t, x = signal(0.4)
    x[t > 0.2] = 0.3 * X2
    events = feed(det, t, x)
    assert [e.active for e in events] == [True, False]
    assert events[1].t > 0.2 + (cfg.clear_windows - 1) * cfg.hop


def test_exponents_label_the_chatter():
    cfg = MonitorConfig()
    det = ChatterDetector(cfg, 0.0, X2, RATE)
    t, x = signal(0.2)
    feed(det, t, x)
    det.push_exponent(10.0, 1 / 2000.0)
    assert det.label == 'periodic'
    for _ in range(int(cfg.chaos_windows)):
        det.push_exponent(2400.0, 1 / 2000.0)
    assert det.label == 'chaotic'
    det.push_exponent(-5.0, 1 / 2000.0)
    assert det.label == 'periodic'


def test_nan_samples_and_repeated_times_are_dropped():
    det = ChatterDetector(MonitorConfig(), 0.0, X2, RATE)
    t, x = signal(0.1)
    x[::7] = np.nan
    feed(det, t, x)
    det.push(t[:100], x[:100])               # a repeated block: ignored
    assert det.active


def test_bad_configuration_is_refused():
    with pytest.raises(ValueError, match='amplitude_off'):
        MonitorConfig(amplitude_on=0.01, amplitude_off=0.02)
    with pytest.raises(ValueError, match='hop'):
        MonitorConfig(window=0.01, hop=0.02)
    with pytest.raises(ValueError):
        MonitorConfig(window=-1.0)


def test_slow_forced_motion_with_reseating_is_not_chatter():
    """A valve that follows an 8 Hz flow opens fully and reseats every cycle."""
    det = ChatterDetector(MonitorConfig(), 0.0, X2, RATE)
    t = np.arange(int(0.5 * RATE)) / RATE
    x = np.clip(X2 * (0.6 - 0.9 * np.cos(2 * np.pi * 8.0 * t)), 0.0, X2)
    assert feed(det, t, x) == []


def test_a_gap_in_chatter_does_not_clear_or_spike():
    cfg = MonitorConfig()
    det = ChatterDetector(cfg, 0.0, X2, RATE)
    t, x = signal(0.3)
    keep = (t < 0.1) | (t > 0.14)                      # 40 ms of blocks lost
    events = feed(det, t[keep], x[keep])
    assert [e.active for e in events] == [True]
