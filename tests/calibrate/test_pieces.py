"""The recording's layout read without the model: noise, flow steps and their timing,
chattering spans, the pieces the twin is compared on."""

import math

import numpy as np
import pytest

from valve_twin.calibrate import pieces
from valve_twin.calibrate.synthetic_rig import Sensor


def test_noise_sigma_of_white_noise_on_a_ramp_is_its_std():
    rng = np.random.default_rng(0)
    t = np.arange(20000) * 1e-4
    y = 3.0 * t + rng.normal(0.0, 0.5, t.size)
    assert pieces.noise_sigma(y) == pytest.approx(0.5, rel=0.03)


def _flow(rate_hz: float, rng) -> tuple[np.ndarray, np.ndarray]:
    """0 -> step to 1e-3 at 10.4 ms, hold, ramp to 3e-3 over 20 ms, step down at 60.2 ms."""
    t = np.arange(0.0, 0.1, 1.0 / rate_hz)
    q = np.interp(t, [0, 0.0104, 0.0104001, 0.03, 0.05, 0.0602, 0.0602001, 0.1],
                  [0, 0, 1e-3, 1e-3, 3e-3, 3e-3, 2e-4, 2e-4])
    return t, q + rng.normal(0.0, 2e-6, t.size)


@pytest.mark.parametrize('rate_hz', [1000.0, 10000.0])
def test_flow_steps_finds_the_steps_not_the_ramp(rate_hz):
    t, q = _flow(rate_hz, np.random.default_rng(1))
    found = pieces.flow_steps(t, q)
    assert len(found) == 2
    for (i, j), t_step in zip(found, (0.0104, 0.0602), strict=True):
        assert t[i] <= t_step <= t[j]
        assert t[j] - t[i] <= pieces.STEP_SPAN_S + 1e-12


@pytest.mark.parametrize('bandwidth', [None, 5000.0])
def test_step_time_recovers_a_jump_seen_through_the_transducer(bandwidth):
    rate, t_true = 10000.0, 0.0203370
    fine = np.arange(0.0, 0.04, 1e-7)
    clean = np.where(fine > t_true, 3e5, 1e4)
    seen = Sensor(rate_hz=rate, bandwidth_hz=bandwidth).filter(1e-7, clean)
    tp = np.arange(0.0, 0.04, 1.0 / rate)
    p = np.interp(tp, fine, seen) + np.random.default_rng(2).normal(0.0, 3e3, tp.size)
    found, sd, snr = pieces.step_time(tp, p, 0.020, 0.021, bandwidth, sigma_p=3e3)
    assert 0 < sd < 1e-3 and snr == pytest.approx(2.9e5 / 3e3, rel=0.1)
    tolerance = 5e-6 if bandwidth else 1.0 / rate       # no filter: one sample interval
    assert abs(found - t_true) <= tolerance


def test_chatter_spans_find_a_burst_and_not_a_step():
    rng = np.random.default_rng(3)
    tp = np.arange(0.0, 0.2, 1e-4)
    p = np.where(tp > 0.02, 2e5, 0.0) + rng.normal(0.0, 1e3, tp.size)
    burst = (tp > 0.08) & (tp < 0.12)
    p[burst] += 5e4 * np.sin(2 * math.pi * 700.0 * tp[burst])
    spans = pieces.chatter_spans(tp, p, 1e3)
    assert len(spans) == 1
    start, end = spans[0]
    assert 0.078 <= start <= 0.082 and 0.118 <= end <= 0.122


def test_pieces_leave_out_chatter_and_the_time_after_it():
    steps = [pieces.FlowStep(0.01, 0.011, 0.0105, 1e-6, 0.0, 1e-3),
             pieces.FlowStep(0.2, 0.201, 0.2003, 1e-6, 1e-3, 2e-3)]
    chatter = [(0.05, 0.09)]
    cut = pieces._pieces(0.0, 0.3, steps, chatter)
    blocked = (0.05 - pieces.CHATTER_BEFORE_S, 0.09 + pieces.CHATTER_AFTER_S)
    for piece in cut:
        assert piece.t1 <= blocked[0] or piece.t0 >= blocked[1]
        assert piece.t_compare > piece.t0
    kinds = [p.kind for p in cut]
    assert kinds == ['start', 'step', 'after chatter', 'step']
    step_piece = cut[-1]
    assert step_piece.t0 < 0.2003 < step_piece.t_compare
    assert step_piece.t_compare == pytest.approx(0.201 + pieces.STEP_SETTLE_S)
