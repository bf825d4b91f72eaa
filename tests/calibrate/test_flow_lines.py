"""The measured flow as straight lines: corners found, noise averaged, uncertainties right."""

import numpy as np
import pytest

from valve_twin.calibrate.flow_lines import evaluate, lines

CORNERS = [(0.0, 1e-3), (0.02, 1e-3), (0.05, 4e-3), (0.07, 4e-3), (0.09, 1e-4)]


def _profile(t):
    ts, qs = zip(*CORNERS, strict=True)
    return np.interp(t, ts, qs)


def test_a_hold_ramp_hold_ramp_is_four_lines_meeting_at_its_corners():
    t = np.arange(0.0, 0.09, 1e-3)
    q = _profile(t) + np.random.default_rng(0).normal(0.0, 5e-6, t.size)
    found = lines(t, q, 5e-6)
    assert len(found) == 4
    for line, corner in zip(found[1:], (0.02, 0.05, 0.07), strict=True):
        assert abs(line.t0 - corner) <= 1.5e-3
    error = evaluate(found, t) - _profile(t)
    assert np.sqrt(np.mean(error ** 2)) < 0.5 * 5e-6      # better than the samples


def test_line_uncertainty_is_the_spread_over_noise_draws():
    t = np.arange(0.0, 0.05, 1e-3)
    means, slopes, sds = [], [], []
    for seed in range(400):
        q = 2e-3 + 0.01 * t + np.random.default_rng(seed).normal(0.0, 1e-5, t.size)
        (line,) = lines(t, q, 1e-5)
        means.append(line.mean)
        slopes.append(line.slope)
        sds.append((line.mean_sd, line.slope_sd))
    mean_sd, slope_sd = np.mean(sds, axis=0)
    assert np.std(means) == pytest.approx(mean_sd, rel=0.15)
    assert np.std(slopes) == pytest.approx(slope_sd, rel=0.15)
    assert np.mean(slopes) == pytest.approx(0.01, rel=0.01)


def test_noise_alone_stays_one_line():
    t = np.arange(0.0, 0.2, 1e-3)
    q = 3e-3 + np.random.default_rng(5).normal(0.0, 1e-5, t.size)
    assert len(lines(t, q, 1e-5)) == 1
