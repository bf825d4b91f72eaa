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


def amplitude_of(amp):
    """The amplitude feature (high-passed peak-to-peak / stroke) of the test tone."""
    det = ChatterDetector(MonitorConfig(), 0.0, X2, RATE)
    feed(det, *signal(0.05, amp=amp))
    return det.last.amplitude


def test_the_amplitude_feature_is_the_tones_peak_to_peak_over_the_stroke():
    # 2 kHz at 20 kHz: 10 samples a cycle catch at least cos(pi/10) of the crest; the
    # 300 Hz high-pass passes 2 kHz at 1/sqrt(1 + (0.3/2)^4) = 0.99975
    for amp in (0.004, 0.1):
        assert np.cos(np.pi / 10) * amp * 0.999 < amplitude_of(amp) <= amp * 1.001


def test_the_amplitude_threshold_just_above_and_below():
    a = amplitude_of(0.02)
    above = MonitorConfig(amplitude_on=a * 1.001, amplitude_off=0.5 * a)
    below = MonitorConfig(amplitude_on=a * 0.999, amplitude_off=0.5 * a)
    t, x = signal(0.2, amp=0.02)
    assert feed(ChatterDetector(above, 0.0, X2, RATE), t, x) == []
    assert [e.active for e in feed(ChatterDetector(below, 0.0, X2, RATE), t, x)] == [True]


def test_the_alarm_holds_between_amplitude_off_and_on_and_clears_below_off():
    """Hysteresis: once up, a tone between amplitude_off and amplitude_on keeps chattering."""
    cfg = MonitorConfig(clear_windows=10)          # longer than the windows that straddle
    t, x = signal(0.6)
    middle = (t >= 0.2) & (t < 0.4)
    x[middle] = signal(0.6, amp=0.007)[1][middle]              # 0.005 < 0.007 < 0.01
    x[t >= 0.4] = signal(0.6, amp=0.003)[1][t >= 0.4]          # below amplitude_off
    events = feed(ChatterDetector(cfg, 0.0, X2, RATE), t, x)
    assert [e.active for e in events] == [True, False]
    assert events[1].t > 0.4 + (cfg.clear_windows - 1) * cfg.hop
    # the same middle tone does not raise a fresh alarm
    fresh = ChatterDetector(cfg, 0.0, X2, RATE)
    assert feed(fresh, *signal(0.2, amp=0.007)) == []
    assert fresh.last.amplitude > cfg.amplitude_off and not fresh.last.chattering


def test_the_debounce_counts_consecutive_windows():
    for n in (1, 4):
        cfg = MonitorConfig(set_windows=n)
        events = feed(ChatterDetector(cfg, 0.0, X2, RATE), *signal(0.1))
        assert events[0].t == pytest.approx(cfg.window + (n - 1) * cfg.hop)
    cfg = MonitorConfig(clear_windows=2)
    t, x = signal(0.3)
    x[t > 0.15] = 0.3 * X2
    events = feed(ChatterDetector(cfg, 0.0, X2, RATE), t, x)
    assert [e.active for e in events] == [True, False]
    # quiet from the first window without oscillation in its second half on
    assert 0.15 + cfg.hop <= events[1].t <= 0.15 + cfg.window + 2 * cfg.hop


def test_sustain_is_the_ratio_of_the_halves():
    det = ChatterDetector(MonitorConfig(), 0.0, X2, RATE)
    t, x = signal(0.3, amp=0.4, decay=20.0)
    feed(det, t, x)
    # the envelope falls by exp(-20 * window / 2) from one half to the next
    assert det.last.sustain == pytest.approx(np.exp(-20.0 * 0.01), rel=0.05)
    held = ChatterDetector(MonitorConfig(sustain_ratio=0.8), 0.0, X2, RATE)
    assert [e.active for e in feed(held, t[t < 0.1], x[t < 0.1])] == [True]   # 0.82 >= 0.8
    strict = ChatterDetector(MonitorConfig(sustain_ratio=0.84), 0.0, X2, RATE)
    assert feed(strict, t[t < 0.1], x[t < 0.1]) == []


def test_impacts_without_a_tone_make_chatter():
    """Broadband bouncing between the stops: the impact test decides, not the spectrum."""
    rng = np.random.default_rng(3)
    t = np.arange(int(0.2 * RATE)) / RATE
    x = X2 * np.clip(0.5 + 0.6 * rng.standard_normal(t.size), 0.0, 1.0)
    cfg = MonitorConfig(peak_fraction_on=1.0)                 # no window is that tonal
    det = ChatterDetector(cfg, 0.0, X2, RATE)
    assert [e.active for e in feed(det, t, x)] == [True]
    assert det.last.impacts_per_s > cfg.impact_rate_on
    too_few = ChatterDetector(MonitorConfig(peak_fraction_on=1.0, impact_rate_on=1e6),
                              0.0, X2, RATE)
    assert feed(too_few, t, x) == []


def test_a_pure_tone_is_tonal_and_reports_its_bands():
    det = ChatterDetector(MonitorConfig(), 0.0, X2, RATE)
    feed(det, *signal(0.2, f_hz=800.0))
    assert det.last.window_peak_fraction > 0.9 and det.last.peak_fraction > 0.9
    assert det.last.bands['heavy_poppet'] > 0.95 and det.last.bands['pretension'] < 0.01
    assert det.last.impacts_per_s == 0.0
    # off a bin centre (830 Hz: 16.6 cycles a window) the peak holds 0.99962 of the power
    t, x = signal(0.2, f_hz=830.0)
    below = ChatterDetector(MonitorConfig(peak_fraction_on=0.999), 0.0, X2, RATE)
    assert [e.active for e in feed(below, t, x)] == [True]
    assert 0.999 < below.last.window_peak_fraction < 0.9999
    above = ChatterDetector(MonitorConfig(peak_fraction_on=0.9999), 0.0, X2, RATE)
    assert feed(above, t, x) == []


def test_the_label_waits_for_chaos_windows_in_a_row():
    cfg = MonitorConfig(chaos_windows=3)
    idle = ChatterDetector(cfg, 0.0, X2, RATE)
    idle.push_exponent(1e4, 1e-3)                  # not active: no label
    assert idle.label == 'none'
    det = ChatterDetector(cfg, 0.0, X2, RATE)
    feed(det, *signal(0.2))
    assert det.label == 'unknown' and det.label_pending
    per_cycle = cfg.chaos_per_cycle
    det.push_exponent(per_cycle / 1e-3, 1e-3, sali=0.25)          # exactly at the threshold
    assert det.label == 'periodic' and not det.label_pending
    assert det.exponent == pytest.approx(per_cycle / 1e-3) and det.sali == 0.25
    assert det.exponent_per_cycle == pytest.approx(per_cycle)
    for _ in range(2):
        det.push_exponent(1.01 * per_cycle / 1e-3, 1e-3)
        assert det.label == 'periodic' and det.label_pending
    det.push_exponent(1.01 * per_cycle / 1e-3, 1e-3)
    assert det.label == 'chaotic' and not det.label_pending


def test_clearing_resets_the_label_and_the_exponent():
    cfg = MonitorConfig(chaos_windows=1)
    det = ChatterDetector(cfg, 0.0, X2, RATE)
    t, x = signal(0.4)
    feed(det, t[t <= 0.2], x[t <= 0.2])
    det.push_exponent(1e5, 1e-3)
    assert det.label == 'chaotic'
    events = feed(det, t[t > 0.2], np.full(np.sum(t > 0.2), 0.3 * X2))
    assert [(e.active, e.label) for e in events] == [(False, 'none')]
    assert np.isnan(det.exponent_per_cycle) and det.label_pending
    assert det.events[-1] is events[0] and len(det.events) == 2


def test_bad_rates_and_shapes_are_refused_with_the_value():
    for rate in (0.0, -1.0, float('inf'), float('nan')):
        with pytest.raises(ValueError, match=rf'^rate_hz = {rate} must be positive and finite$'):
            ChatterDetector(MonitorConfig(), 0.0, X2, rate)
    det = ChatterDetector(MonitorConfig(), 0.0, X2, RATE)
    with pytest.raises(ValueError, match=r'^t and x must be 1-D arrays of one length, got '
                                         r'\(3,\), \(2,\)$'):
        det.push(np.zeros(3), np.zeros(2))
    with pytest.raises(ValueError, match='1-D'):
        det.push(np.zeros((2, 2)), np.zeros((2, 2)))
    assert det.push([], []) == []


def test_fewer_than_eight_samples_in_a_window_give_no_features():
    det = ChatterDetector(MonitorConfig(), 0.0, X2, RATE)
    assert det.features(0.01) is None
    det.push(np.arange(8) * 0.0025, np.full(8, 0.3 * X2))       # 400 Hz samples
    assert det.features(0.015) is None                           # 7 in (-0.005, 0.015]
    assert det.features(0.0175) is not None                      # 8 in (-0.0025, 0.0175]


def scripted(det, flags):
    """Replace the window analysis by a script of chattering / quiet windows."""
    from valve_twin.monitor.detector import WindowFeatures
    it = iter(flags)
    det.features = lambda t_end: WindowFeatures(
        t=t_end, amplitude=0.0, sustain=1.0, impacts_per_s=0.0, dominant_hz=float('nan'),
        peak_fraction=0.0, window_peak_fraction=0.0, bands={}, chattering=next(it))
    return [det._evaluate(0.005 * k) for k in range(len(flags))]


def test_the_alarm_state_machine_counts_consecutive_windows():
    det = ChatterDetector(MonitorConfig(set_windows=3, clear_windows=5), 0.0, X2, RATE)
    flags = [True, False, True, True, True,          # rises at the third in a row (4)
             False, False, False, False, True,      # four quiet, then chatter again
             False, False, False, False, False]     # clears at the fifth quiet (14)
    events = scripted(det, flags)
    changes = [(k, e.active, e.label) for k, e in enumerate(events) if e is not None]
    assert changes == [(4, True, 'unknown'), (14, False, 'none')]
    assert det.active is False and det.label == 'none'


def test_a_new_alarm_starts_its_chaos_count_afresh():
    det = ChatterDetector(MonitorConfig(set_windows=1, clear_windows=1, chaos_windows=2),
                          0.0, X2, RATE)
    scripted(det, [True])
    det.push_exponent(1e6, 1e-3)                    # one chaotic estimate of two needed
    scripted(det, [False, True])                    # cleared, raised again
    assert det.label == 'unknown' and det.label_pending
    det.push_exponent(1e6, 1e-3)
    assert det.label == 'periodic' and det.label_pending       # 1 of 2, not 2 of 2


SLOW = 256.0                   # a rate without the high-pass (300 Hz > 0.9 x 128 Hz)


def slow_detector():
    cfg = MonitorConfig(window=1 / 32, hop=1 / 256)          # 8 samples, binary-exact times
    return ChatterDetector(cfg, 0.0, X2, SLOW)


def test_the_window_is_open_at_its_start_and_closed_at_its_end():
    det = slow_detector()
    t = np.arange(17) / SLOW
    x = np.full(17, 0.3 * X2)
    x[8] = 0.9 * X2                                 # exactly at t_end - window
    det.push(t, x)
    assert det.features(16 / SLOW).amplitude == 0.0  # (8/256, 16/256]: not in it
    assert det.features(15 / SLOW).amplitude == pytest.approx(0.6)   # at its end: in it


def test_sustain_of_a_flat_first_half():
    det = slow_detector()
    t = np.arange(9) / SLOW
    det.push(t, np.full(9, 0.3 * X2))
    assert det.features(8 / SLOW).sustain == 1.0     # nothing moves: 1
    moving = slow_detector()
    x = np.full(9, 0.3 * X2)
    x[7] = 0.4 * X2
    moving.push(t, x)
    assert moving.features(8 / SLOW).sustain == np.inf   # still, then moving: infinite


def unit_detector(**overrides):
    """Stops at 1 m and 2 m (a 1 m stroke), 256 Hz samples, 8-sample windows: exact figures."""
    cfg = MonitorConfig(**{'window': 1 / 32, 'hop': 1 / 256, **overrides})
    return ChatterDetector(cfg, 1.0, 2.0, SLOW)


def alternating(n=17, low=1.375, high=1.625):
    t = np.arange(n) / SLOW
    return t, np.where(np.arange(n) % 2 == 0, low, high)


@pytest.mark.parametrize('overrides', [
    dict(amplitude_on=0.25, amplitude_off=0.25, peak_fraction_on=0.0),   # p2p 0.25 of 1 m
    dict(sustain_ratio=1.0, peak_fraction_on=0.0),                       # halves alike: 1
    dict(peak_fraction_on=0.0),                                          # no tone: share 0
])
def test_a_window_exactly_at_a_threshold_chatters(overrides):
    det = unit_detector(**overrides)
    det.push(*alternating())
    feats = det.features(16 / SLOW)
    assert feats.t == 16 / SLOW
    assert feats.amplitude == 0.25 and feats.sustain == 1.0 and feats.chattering


def test_an_impact_rate_exactly_at_the_threshold_chatters():
    det = unit_detector(peak_fraction_on=1.0)
    t, x = alternating(low=1.0, high=2.0)           # stop to stop every sample
    det.push(t, x)
    rate = det.features(16 / SLOW).impacts_per_s
    assert rate == 8 * 32.0                          # 8 impacts in the 1/32 s window
    at = unit_detector(peak_fraction_on=1.0, impact_rate_on=rate)
    at.push(t, x)
    assert at.features(16 / SLOW).chattering


def test_impacts_count_in_the_open_start_closed_end_window():
    det = unit_detector()
    t = np.arange(17) / SLOW
    x = np.full(17, 1.5)
    x[[8, 16]] = 2.0                                  # at t_end - window and at t_end
    det.push(t, x)
    assert det.features(16 / SLOW).impacts_per_s == 32.0     # one impact: the one at t_end


def test_a_quiet_window_reports_no_spectrum():
    det = unit_detector()
    det.push(np.arange(17) / SLOW, np.full(17, 1.5))
    feats = det.features(16 / SLOW)
    assert np.isnan(feats.dominant_hz) and feats.peak_fraction == 0.0
    assert feats.window_peak_fraction == 0.0
    assert feats.bands == {'heavy_poppet': 0.0, 'pretension': 0.0}


def test_a_fresh_detector_and_slow_rates():
    det = ChatterDetector(MonitorConfig(), 0.0, X2, 0.5)        # half a hertz is a rate
    assert det.active is False and det.last is None and det.label == 'none'
    assert np.isnan(det.exponent) and np.isnan(det.exponent_per_cycle) and np.isnan(det.sali)
    first = ChatterDetector(MonitorConfig(set_windows=1, chaos_windows=2), 0.0, X2, RATE)
    scripted(first, [True])
    first.push_exponent(1e6, 1e-3)
    assert first.label == 'periodic'                            # 1 of 2 chaotic windows


def test_a_gap_restarts_the_high_pass_so_a_level_change_across_it_is_no_spike():
    # across blocks: 10 ms at one level, 5 ms lost, 10 ms at another
    det = ChatterDetector(MonitorConfig(), 0.0, X2, RATE)
    t1 = np.arange(200) / RATE
    t2 = 0.015 + np.arange(200) / RATE
    det.push(t1, np.full(200, 0.3 * X2))
    det.push(t2, np.full(200, 0.6 * X2))
    assert np.max(np.abs(det._xh[-200:])) < 1e-12 * X2
    # inside one block
    one = ChatterDetector(MonitorConfig(), 0.0, X2, RATE)
    one.push(np.concatenate([t1, t2]), np.concatenate([np.full(200, 0.3 * X2),
                                                       np.full(200, 0.6 * X2)]))
    assert np.max(np.abs(one._xh[-200:])) < 1e-12 * X2
    # without a gap the same jump rings through the filter
    joined = ChatterDetector(MonitorConfig(), 0.0, X2, RATE)
    joined.push(np.arange(400) / RATE, np.concatenate([np.full(200, 0.3 * X2),
                                                        np.full(200, 0.6 * X2)]))
    assert np.max(np.abs(joined._xh[-200:])) > 0.1 * X2


def test_the_cross_checks_of_the_configuration_name_both_values():
    for kw, message in [
            (dict(amplitude_on=0.01, amplitude_off=0.02),
             'amplitude_off = 0.02 must not exceed amplitude_on = 0.01'),
            (dict(contact_band=0.004, release_band=0.003),
             'release_band = 0.003 must be >= contact_band = 0.004'),
            (dict(window=0.05, spectrum_window=0.04),
             'spectrum_window = 0.04 s must be >= window = 0.05 s'),
            (dict(window=0.01, hop=0.02), 'hop = 0.02 s must not exceed window = 0.01 s')]:
        with pytest.raises(ValueError) as info:
            MonitorConfig(**kw)
        assert str(info.value) == message
    # equal is allowed
    MonitorConfig(amplitude_on=0.01, amplitude_off=0.01)
    MonitorConfig(contact_band=0.004, release_band=0.004)
    MonitorConfig(window=0.05, spectrum_window=0.05)
    MonitorConfig(window=0.01, hop=0.01)
