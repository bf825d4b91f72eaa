"""The online monitor on streamed valve runs: no false alarms, correct alarms and labels.

Cells of the paper's tables (docs/indicators.md has the full table from
bench/chatter_validation.py); runs from rest, streamed in 20 ms blocks like the sim node.
"""

from __future__ import annotations

import numpy as np
import pytest

from valve_twin.contract import OUTPUT_RATE_HZ, V, X
from valve_twin.core.flow_input import constant_flow, table_flow
from valve_twin.core.model import ValveModel, lpm_to_si
from valve_twin.core.params import ValveParams
from valve_twin.integrate.session import simulate_rodas
from valve_twin.monitor.config import MonitorConfig
from valve_twin.monitor.online import OnlineMonitor


def stream(overrides, spec, duration):
    model = ValveModel(ValveParams(**overrides))
    traj = simulate_rodas(model, spec, duration, rate_hz=OUTPUT_RATE_HZ)
    mon = OnlineMonitor(model, MonitorConfig(), OUTPUT_RATE_HZ)
    rows = np.column_stack([traj.t, traj.y, traj.q])
    for i in range(0, rows.shape[0], 400):
        mon.push(rows[i:i + 400])
    return mon


@pytest.mark.parametrize('overrides,q', [
    ({'mass': 0.0005}, 100.0),          # baseline-light poppet: settles
    ({'mass': 0.0305}, 50.0),           # start-up chattering sequence that decays
    ({'mass': 0.0305}, 10.0),           # slowly decaying heavy-poppet oscillation
    ({'pretension': 30.0}, 100.0),
    ({'pretension': 90.0}, 500.0),      # pinned on the upper stop
])
def test_no_false_alarm_on_stable_cells(overrides, q):
    mon = stream(overrides, constant_flow(lpm_to_si(q)), 0.3)
    assert mon.detector.events == []
    assert not mon.detector.active


@pytest.mark.parametrize('overrides,q,label,band', [
    ({'pretension': 30.0}, 50.0, 'periodic', (2100.0, 2900.0)),
    ({'pretension': 60.0}, 10.0, 'chaotic', (1500.0, 2900.0)),
    ({'mass': 0.0305}, 100.0, 'periodic', (400.0, 1200.0)),
])
def test_chattering_cells_raise_the_alarm_with_their_type(overrides, q, label, band):
    mon = stream(overrides, constant_flow(lpm_to_si(q)), 0.4)
    det = mon.detector
    assert det.active and [e.active for e in det.events] == [True]
    assert det.label == label
    assert band[0] <= det.last.dominant_hz <= band[1]
    assert not mon.exponent_failures


def test_alarm_latency_after_a_flow_step():
    """Quiet at 100 L/min (F0 = 30 N), chatter after a step to 50 L/min at 0.15 s."""
    t_step = 0.15
    spec = table_flow([0.0, t_step], [lpm_to_si(100.0), lpm_to_si(50.0)], hold=True)
    mon = stream({'pretension': 30.0}, spec, 0.3)
    raised = [e.t for e in mon.detector.events if e.active]
    assert raised and raised[0] > t_step
    cfg = MonitorConfig()
    latency = raised[0] - t_step
    # at best one window plus the debounce; the oscillation must first build up
    assert cfg.window <= latency + 1e-9 < 0.1


def test_gaps_nan_rows_and_a_restart_in_the_stream_do_not_break_the_monitor():
    """Lost blocks, NaN rows and time running backwards (a replay starting over) are
    absorbed: no exception, no false alarm on a settled valve, and chatter still found."""
    model = ValveModel(ValveParams(pretension=30.0))
    quiet = simulate_rodas(model, constant_flow(lpm_to_si(100.0)), 0.2, rate_hz=OUTPUT_RATE_HZ)
    rows = np.column_stack([quiet.t, quiet.y, quiet.q])
    rows[1000:1010, X] = np.nan                      # NaN samples
    rows = np.delete(rows, np.s_[2000:2800], axis=0)  # a 40 ms gap
    mon = OnlineMonitor(model, MonitorConfig(), OUTPUT_RATE_HZ)
    for i in range(0, rows.shape[0], 400):
        mon.push(rows[i:i + 400])
    mon.push(rows[:400])                             # time goes backwards: ignored here
    assert mon.detector.events == [] and not mon.exponent_failures
    loud = simulate_rodas(model, constant_flow(lpm_to_si(50.0)), 0.3, rate_hz=OUTPUT_RATE_HZ)
    rows = np.column_stack([loud.t, loud.y, loud.q])
    rows[::97, V] = np.inf
    mon = OnlineMonitor(model, MonitorConfig(), OUTPUT_RATE_HZ)
    for i in range(0, rows.shape[0], 400):
        mon.push(rows[i:i + 400])
    assert mon.detector.active and mon.detector.label == 'periodic'


def test_no_alarm_while_the_valve_follows_the_dyno_sine():
    """The baseline valve under the dyno's 8 Hz sine (0-100 L/min) opens and reseats every
    cycle: forced motion, not chatter."""
    from valve_twin.core.profiles import build_profile
    q100 = lpm_to_si(100.0)
    spec = build_profile('sine', amplitude=q100 / 2, frequency=8.0, offset=q100 / 2)
    mon = stream({}, spec, 1.0)
    assert mon.detector.events == []
