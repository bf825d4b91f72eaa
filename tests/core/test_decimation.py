"""The anti-aliased decimation of the scalar topics: no false peaks, the envelope exact."""

from __future__ import annotations

import numpy as np
import pytest

from valve_twin.contract import OUTPUT_RATE_HZ, SCALAR_RATE_HZ
from valve_twin.core.decimation import Decimator

RATE = OUTPUT_RATE_HZ
FACTOR = round(OUTPUT_RATE_HZ / SCALAR_RATE_HZ)   # 20 kHz -> 1 kHz, as the sim decimates


def _stream(x: np.ndarray, block: int = 400):
    dec = Decimator(RATE, FACTOR, x.shape[1])
    t = np.arange(x.shape[0]) / RATE
    parts = [dec.push(t[k:k + block], x[k:k + block]) for k in range(0, x.shape[0], block)]
    return (np.concatenate([p.t for p in parts]), np.concatenate([p.values for p in parts]),
            np.concatenate([p.low for p in parts]), np.concatenate([p.high for p in parts]))


def _amplitude_at(y: np.ndarray, f: float, rate: float) -> float:
    """Amplitude of the f [Hz] component of y (a Hann-windowed DFT)."""
    w = np.hanning(y.size)
    spec = np.abs(np.fft.rfft((y - y.mean()) * w)) * 2 / w.sum()
    freq = np.fft.rfftfreq(y.size, 1 / rate)
    return float(spec[np.argmin(np.abs(freq - f))])


@pytest.mark.parametrize('f_chatter', [743.0, 1100.0, 2300.0, 560.0])
def test_a_chatter_above_the_new_nyquist_leaves_no_false_peak(f_chatter):
    """Picking every 20th sample folds 743 Hz onto 257 Hz at full strength; the filter
    leaves about 1e-4 of it (80 dB down), wherever it would fold."""
    n = 40000
    x = np.sin(2 * np.pi * f_chatter * np.arange(n) / RATE)[:, None]
    t, y, _, _ = _stream(x)
    alias = abs(f_chatter - 1000.0 * round(f_chatter / 1000.0))
    naive = x[::FACTOR, 0]
    assert _amplitude_at(naive[200:], alias, 1000.0) > 0.5      # what plain picking shows
    assert _amplitude_at(y[200:, 0], alias, 1000.0) < 1.2e-4     # 80 dB down, DC gain 1


def test_slow_motion_passes_and_the_output_lies_on_the_grid():
    n = 40000
    x = np.sin(2 * np.pi * 100.0 * np.arange(n) / RATE)[:, None]
    t, y, _, _ = _stream(x, block=373)            # blocks that do not divide the grid
    np.testing.assert_allclose(t, np.arange(0, n, FACTOR) / RATE)
    assert _amplitude_at(y[200:, 0], 100.0, 1000.0) == pytest.approx(1.0, rel=0.015)


def test_the_envelope_is_the_min_and_max_of_each_interval():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(4000, 2))
    t, _, low, high = _stream(x, block=333)
    # interval j ends at sample 20 j: samples 20 (j - 1) + 1 .. 20 j (the first: sample 0)
    ends = np.arange(0, 4000, FACTOR)
    for j in (0, 1, 7, len(ends) - 1):
        a = 0 if j == 0 else ends[j - 1] + 1
        seg = x[a:ends[j] + 1]
        np.testing.assert_array_equal(low[j], seg.min(axis=0))
        np.testing.assert_array_equal(high[j], seg.max(axis=0))
    assert low.shape == high.shape == (ends.size, 2)


def test_the_reported_delay_is_the_filter_delay():
    """A slow ramp comes out late by delay_s."""
    dec = Decimator(RATE, FACTOR, 1)
    t = np.arange(20000) / RATE
    out = dec.push(t, t[:, None])
    late = out.t > 0.2
    lag = np.median(out.t[late] - out.values[late, 0])
    assert lag == pytest.approx(dec.delay_s, rel=0.02)
    assert 1e-3 < dec.delay_s < 5e-3


def test_factor_one_passes_every_sample_unfiltered_with_no_delay():
    dec = Decimator(RATE, 1, 2)
    assert dec.rate_out == RATE and dec.delay_s == 0.0
    x = np.arange(10.0).reshape(5, 2)
    out = dec.push(np.arange(5) / RATE, x)
    np.testing.assert_array_equal(out.values, x)
    np.testing.assert_array_equal(out.low, x)
    np.testing.assert_array_equal(out.high, x)
    np.testing.assert_array_equal(out.t, np.arange(5) / RATE)
    with pytest.raises(ValueError, match=r'^factor = 0 must be >= 1$'):
        Decimator(RATE, 0, 1)


def test_a_steady_signal_reads_true_from_the_first_sample():
    """Unit gain at DC and a filter state started on the first sample: no start-up ramp."""
    dec = Decimator(RATE, FACTOR, 2)
    assert dec.rate_out == pytest.approx(1000.0)
    x = np.tile([2.5e5, -3.0], (4000, 1))
    out = dec.push(np.arange(4000) / RATE, x)
    np.testing.assert_allclose(out.values, x[::FACTOR], rtol=1e-9)


def test_an_empty_block_changes_nothing_and_the_envelope_spans_blocks():
    dec = Decimator(RATE, 4, 1)
    empty = dec.push(np.empty(0), np.empty((0, 1)))
    assert empty.t.size == 0 and empty.values.shape == (0, 1) and empty.low.shape == (0, 1)
    first = dec.push(np.arange(1) / RATE, [[5.0]])          # sample 0: an output
    assert first.t.size == 1 and first.low[0, 0] == first.high[0, 0] == 5.0
    part = dec.push(np.arange(1, 3) / RATE, [[9.0], [-1.0]])   # samples 1-2: no output
    assert part.t.size == 0 and part.low.shape == (0, 1)
    out = dec.push(np.arange(3, 9) / RATE, [[2.0], [3.0], [4.0], [0.5], [7.0], [6.0]])
    # output samples 4 and 8: intervals 1..4 and 5..8
    np.testing.assert_array_equal(out.t, np.array([4, 8]) / RATE)
    np.testing.assert_array_equal(out.low[:, 0], [-1.0, 0.5])
    np.testing.assert_array_equal(out.high[:, 0], [9.0, 7.0])


def test_the_envelope_carries_the_samples_after_the_last_output_into_the_next_block():
    dec = Decimator(RATE, 4, 2)
    x = np.array([[0.0, 0.0], [1.0, -1.0], [2.0, -2.0], [3.0, -3.0], [4.0, -4.0],
                  [50.0, -60.0], [6.0, -6.0], [7.0, -7.0], [8.0, -8.0]])
    first = dec.push(np.arange(6) / RATE, x[:6])        # outputs at samples 0 and 4
    np.testing.assert_array_equal(first.t, np.array([0, 4]) / RATE)
    empty = dec.push(np.empty(0), np.empty((0, 2)))
    assert empty.high.shape == (0, 2) and empty.low.shape == (0, 2)
    second = dec.push(np.arange(6, 9) / RATE, x[6:])    # output at sample 8: interval 5..8
    np.testing.assert_array_equal(second.low, [[6.0, -60.0]])
    np.testing.assert_array_equal(second.high, [[50.0, -6.0]])
