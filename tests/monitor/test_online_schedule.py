"""When the online monitor asks for exponent estimates, and what it does with the answers.

A scripted estimator stands in for the tangent integration: it records each job offered
and hands back the outcomes a test queues, so the schedule is exact.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from valve_twin.contract import OUTPUT_RATE_HZ
from valve_twin.core.model import ValveModel
from valve_twin.monitor.config import MonitorConfig
from valve_twin.monitor.exponent_worker import Outcome
from valve_twin.monitor.online import OnlineMonitor
from valve_twin.monitor.online_ftle import ExponentEstimate

RATE = OUTPUT_RATE_HZ


class Scripted:
    """An estimator that accepts (or refuses) jobs and returns queued outcomes."""

    def __init__(self, accept=True):
        self.accept = accept
        self.offered = []
        self.queued = []

    def submit(self, tag, job):
        self.offered.append(tag)
        return self.accept

    def collect(self):
        out, self.queued = self.queued, []
        return out

    busy = False


def chatter_rows(t0, t1, f_hz=2000.0):
    model = ValveModel()
    x2 = model.params.lift_max
    t = np.arange(round(t0 * RATE), round(t1 * RATE)) / RATE
    x = x2 * (0.3 + 0.05 * np.sin(2 * np.pi * f_hz * t))
    return np.column_stack([t, x, np.zeros_like(t), np.full_like(t, 1e5), np.full_like(t, 1e-3)])


def feed(monitor, rows, block=400):
    events = []
    for i in range(0, rows.shape[0], block):
        events += monitor.push(rows[i:i + block])
    return events


def estimate(lam):
    return ExponentEstimate(t_start=0.0, t_end=0.0, lambda_1=lam, per_cycle=lam / 2000.0,
                            sali=0.5)


def test_no_estimate_before_the_alarm_then_one_per_block_until_labelled():
    cfg = MonitorConfig()
    est = Scripted()
    mon = OnlineMonitor(ValveModel(), cfg, RATE, estimator=est)
    events = feed(mon, chatter_rows(0.0, 0.02))
    assert events == [] and est.offered == []                 # no alarm: nothing asked
    events = feed(mon, chatter_rows(0.02, 0.1))
    assert [e.active for e in events] == [True]
    # from the block that raised the alarm on, one job per 20 ms block (the label pends,
    # so the next is due a hop later), tagged (t_now, dominant period)
    ends = [tag[0] for tag in est.offered]
    assert ends[0] >= events[0].t and np.allclose(np.diff(ends), 0.02)
    assert all(tag[1] == pytest.approx(1 / 2000.0, rel=0.02) for tag in est.offered)
    assert mon.samples == 2000 and mon.t_last == pytest.approx(0.1 - 1 / RATE)


def test_a_labelled_alarm_waits_ftle_interval_for_the_next_estimate():
    cfg = MonitorConfig(chaos_windows=1)
    est = Scripted()
    mon = OnlineMonitor(ValveModel(), cfg, RATE, estimator=est)
    feed(mon, chatter_rows(0.0, 0.1))
    t_now, period = est.offered[-1]
    est.queued.append(Outcome((t_now, period), value=estimate(10.0)))   # periodic
    n = len(est.offered)
    feed(mon, chatter_rows(0.1, 0.12))                      # collects: labelled
    assert mon.detector.label == 'periodic' and mon.detector.sali == 0.5
    assert mon.next_exponent_t == pytest.approx(t_now + cfg.ftle_interval)
    assert len(est.offered) == n                             # paused
    feed(mon, chatter_rows(0.12, t_now + cfg.ftle_interval + 0.02))
    assert len(est.offered) == n + 1                         # due again after the pause


def test_a_refused_job_is_offered_again_a_hop_later():
    cfg = MonitorConfig()
    est = Scripted(accept=False)
    mon = OnlineMonitor(ValveModel(), cfg, RATE, estimator=est)
    feed(mon, chatter_rows(0.0, 0.1))
    t_now = est.offered[-1][0]
    assert mon.next_exponent_t == pytest.approx(t_now + cfg.hop)


def test_a_failed_estimate_is_logged_with_its_time_and_pauses():
    cfg = MonitorConfig()
    est = Scripted()
    mon = OnlineMonitor(ValveModel(), cfg, RATE, estimator=est)
    feed(mon, chatter_rows(0.0, 0.1))
    t_now, period = est.offered[-1]
    est.queued.append(Outcome((0.0987654, period), error=FloatingPointError('collapsed')))
    mon.collect()
    assert mon.exponent_failures == ['t = 0.0988 s: collapsed']
    assert mon.next_exponent_t == pytest.approx(max(t_now + cfg.hop,
                                                    0.0987654 + cfg.ftle_interval))
    assert mon.detector.label == 'unknown'
    # a failure does not hide the outcomes that follow it
    est.queued += [Outcome((t_now, period), error=ValueError('short')),
                   Outcome((t_now, period), value=estimate(10.0))]
    mon.collect()
    assert mon.exponent_failures[-1] == f't = {t_now:.4f} s: short'
    assert mon.detector.label == 'periodic'


def test_an_estimate_that_arrives_after_the_alarm_cleared_is_dropped():
    cfg = MonitorConfig()
    est = Scripted()
    mon = OnlineMonitor(ValveModel(), cfg, RATE, estimator=est)
    feed(mon, chatter_rows(0.0, 0.1))
    quiet = chatter_rows(0.1, 0.3)
    quiet[:, 1] = 0.3 * mon.model.params.lift_max
    events = feed(mon, quiet)
    assert [e.active for e in events] == [False]
    est.queued.append(Outcome(est.offered[-1], value=estimate(1e6)))
    mon.collect()
    assert mon.detector.label == 'none' and math.isnan(mon.detector.exponent)


def test_rows_without_a_time_and_rows_from_the_past_are_dropped():
    mon = OnlineMonitor(ValveModel(), MonitorConfig(), RATE, estimator=Scripted())
    rows = chatter_rows(0.0, 0.01)
    rows[5, 0] = np.nan
    assert mon.push(rows) == []
    assert mon.samples == rows.shape[0] - 1
    assert mon.push(rows[:50]) == [] and mon.samples == rows.shape[0] - 1
    assert mon.push(rows[-1:]) == [] and mon.samples == rows.shape[0] - 1   # the last, again
    assert mon.push(np.empty((0, 5))) == []
    assert mon.t_last == rows[-1, 0]


def test_the_exponents_use_the_configured_tolerance():
    mon = OnlineMonitor(ValveModel(), MonitorConfig(ftle_rtol=1e-6), RATE)
    assert mon.exponents.rtol == 1e-6
    assert type(mon.estimator).__name__ == 'InlineEstimator'     # offline by default
