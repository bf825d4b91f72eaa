"""Spectra: dominant frequency, concentration, bands, and the online buffer."""

from __future__ import annotations

import numpy as np
import pytest

from valve_twin.chaos.spectra import SlidingSpectrum, summarize, welch_psd

RATE = 20000.0


def tone(f_hz, n=4000, amp=1e-4, phase=0.3):
    t = np.arange(n) / RATE
    return amp * np.sin(2 * np.pi * f_hz * t + phase)


@pytest.mark.parametrize('f_hz', [437.0, 745.3, 2213.0, 6631.0])
def test_dominant_frequency_of_a_tone_within_a_fraction_of_a_bin(f_hz):
    s = summarize(tone(f_hz), RATE, segment=1024)
    bin_hz = RATE / 1024
    assert abs(s.dominant_hz - f_hz) < 0.25 * bin_hz
    assert s.peak_fraction > 0.9


def test_broadband_noise_has_no_concentrated_peak():
    rng = np.random.default_rng(1)
    s = summarize(rng.standard_normal(8000), RATE, segment=1024)
    assert s.peak_fraction < 0.05


def test_band_shares_follow_the_power():
    x = tone(800.0) + tone(2500.0, amp=0.5e-4)
    s = summarize(x, RATE, segment=1024,
                  bands={'heavy': (400.0, 1200.0), 'pretension': (2100.0, 2900.0)})
    assert s.bands['heavy'] == pytest.approx(0.8, abs=0.03)
    assert s.bands['pretension'] == pytest.approx(0.2, abs=0.03)
    assert s.rms == pytest.approx(np.std(x))


def test_sliding_buffer_equals_the_offline_spectrum_of_its_samples():
    x = tone(1000.0, n=10000) + tone(3000.0, n=10000, amp=2e-5)
    buf = SlidingSpectrum(RATE, 2048, segment=1024)
    for chunk in np.array_split(x, 37):
        buf.push(chunk)
    assert buf.full
    np.testing.assert_array_equal(buf.values(), x[-2048:])
    online, offline = buf.summary(), summarize(x[-2048:], RATE, segment=1024)
    assert online.dominant_hz == offline.dominant_hz
    assert online.peak_fraction == offline.peak_fraction


def test_short_or_bad_input_is_refused():
    with pytest.raises(ValueError, match='8 samples'):
        welch_psd(np.zeros(3), RATE)
    with pytest.raises(ValueError, match='rate_hz'):
        welch_psd(np.zeros(100), 0.0)
    assert SlidingSpectrum(RATE, 64).summary() is None
