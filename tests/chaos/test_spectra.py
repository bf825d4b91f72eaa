"""Spectra: dominant frequency, concentration, bands, and the online buffer."""

from __future__ import annotations

import numpy as np
import pytest

from valve_twin.chaos.spectra import dominant_frequency, SlidingSpectrum, summarize, welch_psd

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


@pytest.mark.parametrize('n, segment', [(4000, 1024), (3001, 511), (1000, 1000), (700, 1024),
                                        (9, 8)])
def test_welch_psd_is_scipys_welch(n, segment):
    from scipy import signal
    rng = np.random.default_rng(n)
    x = rng.standard_normal(n) + 3.0
    f, psd = welch_psd(x, RATE, segment=segment)
    f_ref, psd_ref = signal.welch(x, RATE, 'hann', nperseg=min(segment, n),
                                  detrend='constant', scaling='density')
    np.testing.assert_allclose(f, f_ref, rtol=1e-12)
    np.testing.assert_allclose(psd, psd_ref, rtol=1e-9, atol=1e-18)


def test_the_psd_integrates_to_the_variance():
    x = tone(1250.0, n=8192, amp=2.0)                     # a bin-centred tone: variance 2
    f, psd = welch_psd(x, RATE, segment=1024)
    assert np.sum(psd) * (f[1] - f[0]) == pytest.approx(2.0, rel=0.01)


def test_dominant_frequency_is_the_vertex_of_the_log_parabola():
    freqs = np.arange(64) * 10.0
    f0 = 203.7
    psd = np.exp(-((freqs - f0) / 15.0) ** 2)           # log psd: an exact parabola
    assert dominant_frequency(freqs, psd) == pytest.approx(f0, abs=1e-9)
    # below f_min the peak is not searched; none left above it: nan
    assert dominant_frequency(freqs, psd, f_min=300.0) == pytest.approx(300.0 + 10.0)
    assert np.isnan(dominant_frequency(freqs, psd, f_min=1e4))
    assert np.isnan(dominant_frequency(freqs, np.zeros(64)))


def test_a_peak_at_the_edge_or_dc_is_not_refined():
    freqs = np.arange(8) * 10.0
    rising = np.arange(1.0, 9.0)
    assert dominant_frequency(freqs, rising) == 70.0                # last bin: as is
    dc = np.array([100.0, 1.0, 0.5, 0.25, 0.1, 0.1, 0.1, 0.1])
    assert dominant_frequency(freqs, dc) == 10.0                     # DC is never the peak
    flat_top = np.array([0.0, 1.0, 4.0, 4.0, 1.0, 0.0, 0.0, 0.0])
    assert dominant_frequency(freqs, flat_top) == pytest.approx(25.0)   # halfway: +0.5 bin
    zero_side = np.array([0.0, 0.0, 4.0, 1.0, 0.0, 0.0, 0.0, 0.0])
    assert dominant_frequency(freqs, zero_side) == 20.0              # log of 0: unrefined


def test_summary_of_silence_and_of_power_only_below_f_min():
    quiet = summarize(np.full(256, 5.0), RATE, bands={'a': (0.0, 100.0)})
    assert np.isnan(quiet.dominant_hz) and quiet.peak_fraction == 0.0
    assert quiet.bands == {'a': 0.0} and quiet.rms == 0.0
    slow = summarize(tone(100.0, n=4000), RATE, segment=1024, f_min=5000.0)
    assert slow.peak_fraction < 0.5                    # the 100 Hz tone does not count


def test_the_peak_share_counts_two_bins_either_side():
    # Hann: a bin-centred tone puts power 1 in its bin and 1/4 in each neighbour (1.5 in
    # all). Tones of power 1 and 1/4 three bins apart: bins 98-102 hold 1.5 of the first
    # and 1/4 * 1/4 of the second (its bin 102), of 1.5 * (1 + 1/4): a share of 5/6
    bin_hz = RATE / 1000
    x = tone(100 * bin_hz, n=8000, amp=1.0) + tone(103 * bin_hz, n=8000, amp=0.5)
    s = summarize(x, RATE, segment=1000)
    assert s.dominant_hz == pytest.approx(100 * bin_hz, abs=1e-6)
    assert s.peak_fraction == pytest.approx(5 / 6, rel=1e-6)


def test_sliding_buffer_before_it_is_full_and_with_a_long_push():
    with pytest.raises(ValueError, match=r'^length = 7 samples is too short for a spectrum$'):
        SlidingSpectrum(RATE, 7)
    buf = SlidingSpectrum(RATE, 16, segment=1024)
    assert buf.segment == 16 and buf.rate_hz == RATE and buf.bands == {}
    buf.push(np.arange(5.0))
    assert not buf.full and buf.summary() is None
    np.testing.assert_array_equal(buf.values(), np.arange(5.0))
    buf.push(np.arange(100.0))                          # longer than the buffer
    assert buf.full
    np.testing.assert_array_equal(buf.values(), np.arange(84.0, 100.0))
    SlidingSpectrum(RATE, 8)                             # 8 samples are enough
    banded = SlidingSpectrum(RATE, 2048, bands={'b': (900.0, 1100.0)})
    x = tone(1013.0, n=2048)
    banded.push(x)
    assert banded.summary() == summarize(x, RATE, bands={'b': (900.0, 1100.0)}, segment=1024)
    assert banded.summary().bands['b'] > 0.99
    short = SlidingSpectrum(RATE, 2048, segment=512)
    short.push(x)
    assert short.summary() == summarize(x, RATE, segment=512)
    assert short.summary() != summarize(x, RATE, segment=1024)


def test_error_messages_name_the_value():
    with pytest.raises(ValueError, match=r'^need at least 8 samples for a spectrum, got 7$'):
        welch_psd(np.zeros(7), RATE)
    with pytest.raises(ValueError, match=r'^rate_hz = -1.0 must be positive$'):
        welch_psd(np.zeros(8), -1.0)
