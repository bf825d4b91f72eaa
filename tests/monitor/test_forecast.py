"""The predictive warning: the twin run ahead warns before chatter that the reactive alarm
then confirms, stays quiet where the valve does, and reuses its forecast while the valve
follows it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from valve_twin.contract import OUTPUT_RATE_HZ
from valve_twin.core.flow_input import samples_with_corners, table_flow
from valve_twin.core.model import ValveModel
from valve_twin.core.params import LPM, ValveParams
from valve_twin.core.profiles import build_profile
from valve_twin.errors import ParameterError
from valve_twin.integrate.session import simulate_rodas
from valve_twin.monitor.config import MonitorConfig
from valve_twin.monitor.forecast import Forecaster
from valve_twin.monitor.online import OnlineMonitor
from valve_twin.monitor.onset import episode_start

BLOCK = int(OUTPUT_RATE_HZ * 0.02)


CONFIG = MonitorConfig()


def _stream(overrides, spec, duration, config=CONFIG, announce=True):
    """The sim's run of the profile as the dyno sends it, streamed through the alarm and
    the forecaster: (forecaster, alarm times [s], physical onset [s] or None)."""
    model = ValveModel(ValveParams(**overrides))
    ts, qs = samples_with_corners(spec, np.arange(0, int(duration * 1000) + 1) / 1000.0)
    traj = simulate_rodas(model, table_flow(ts, qs), duration, rate_hz=OUTPUT_RATE_HZ)
    mon = OnlineMonitor(model, config, OUTPUT_RATE_HZ)
    fc = Forecaster(model, config, OUTPUT_RATE_HZ)
    if announce:
        assert fc.offer_commands(np.column_stack([ts, qs]), 0.0) is None
    rows = np.column_stack([traj.t, traj.y, traj.q])
    for i in range(0, rows.shape[0], BLOCK):
        mon.push(rows[i:i + BLOCK])
        fc.push(rows[i:i + BLOCK], hold=mon.detector.active)
    alarms = [e.t for e in mon.detector.events if e.active]
    stroke = model.params.lift_max - model.params.lift_min
    onset = episode_start(traj.t, traj.x, stroke, config.amplitude_on, config.highpass_hz,
                          alarms[0]) if alarms else None
    return fc, alarms, onset


def _ramp(a, b, t0, t1):
    return build_profile('ramp', q0=a * LPM, q1=b * LPM, t_start=t0, t_end=t1)


def test_a_ramp_through_the_hopf_point_is_warned_well_before_chatter():
    # F0 = 30 N: stable above 53.6 L/min, chatter below
    fc, alarms, onset = _stream({'pretension': 30.0}, _ramp(100, 20, 0.1, 0.3), 0.45)
    assert alarms and onset is not None
    warnings = [e for e in fc.events if e.active]
    assert warnings, 'no warning before the chatter'
    assert onset - warnings[0].t >= 0.02                  # at least 20 ms ahead
    assert warnings[0].t < alarms[0]
    assert warnings[0].onset_t == pytest.approx(onset, abs=5e-3)   # and when it comes


def test_a_ramp_that_stops_short_of_the_hopf_point_raises_no_warning():
    fc, alarms, _ = _stream({'pretension': 30.0}, _ramp(100, 65, 0.1, 0.3), 0.45)
    assert alarms == [] and fc.events == []
    assert fc.stats.runs >= 15 and fc.stats.failed == 0


def test_a_heavy_poppets_start_up_into_chatter_is_warned_though_its_equilibrium_is_stable():
    step = build_profile('step', q0=0.0, q1=100 * LPM, t_step=0.1)
    fc, alarms, onset = _stream({'mass': 0.0205}, step, 0.25)
    assert alarms and [e.active for e in fc.events][:1] == [True]
    assert onset - fc.events[0].t >= 0.02
    quiet = build_profile('step', q0=10 * LPM, q1=100 * LPM, t_step=0.1)   # from open: pins
    fc, alarms, _ = _stream({'mass': 0.0205}, quiet, 0.25)
    assert alarms == [] and fc.events == []


def test_a_quiet_valve_extends_one_forecast_and_new_commands_start_it_again():
    flow = build_profile('constant', q=40 * LPM)
    fc, _, _ = _stream({}, flow, 0.3)
    assert fc.stats.runs >= 10 and fc.stats.restarts == 1        # kept, only extended
    model = ValveModel(ValveParams())
    fc2 = Forecaster(model, MonitorConfig(), OUTPUT_RATE_HZ)
    traj = simulate_rodas(model, table_flow([0.0, 1.0], [40 * LPM, 40 * LPM]), 0.1,
                          rate_hz=OUTPUT_RATE_HZ)
    rows = np.column_stack([traj.t, traj.y, traj.q])
    fc2.offer_commands(np.array([[0.0, 40 * LPM], [1.0, 40 * LPM]]), 0.0)
    fc2.push(rows[:BLOCK])
    fc2.push(rows[:2 * BLOCK])
    assert fc2.stats.restarts == 1
    fc2.offer_commands(np.array([[0.05, 40 * LPM], [1.0, 40 * LPM]]), 0.04)
    fc2.push(rows[:3 * BLOCK])
    assert fc2.stats.restarts == 2


def test_no_forecast_while_the_alarm_is_up_or_when_switched_off():
    model = ValveModel(ValveParams())
    rows = np.column_stack([np.arange(BLOCK) / OUTPUT_RATE_HZ, np.zeros((BLOCK, 3)),
                            np.full(BLOCK, 10 * LPM)])
    fc = Forecaster(model, MonitorConfig(), OUTPUT_RATE_HZ)
    assert fc.push(rows, hold=True) == [] and fc.stats.runs == 0
    off = Forecaster(model, MonitorConfig(forecast_horizon=0.0), OUTPUT_RATE_HZ)
    assert off.push(rows) == [] and off.stats.runs == 0 and not math.isfinite(off.onset_t)


def test_a_bad_forecast_configuration_is_refused():
    with pytest.raises((ParameterError, ValueError), match='forecast_persist'):
        MonitorConfig(forecast_horizon=0.005, forecast_persist=0.01)
    with pytest.raises(ParameterError, match='forecast_horizon'):
        MonitorConfig(forecast_horizon=-0.1)
    fc = Forecaster(ValveModel(ValveParams()), MonitorConfig(), OUTPUT_RATE_HZ)
    assert 'not finite' in fc.offer_commands(np.array([[0.0, math.nan]]), 0.0)


def test_a_kept_forecast_whose_grid_lies_off_the_telemetrys_still_ends():
    """The telemetry's times half a sample off the kept forecast's grid (a sim that
    resumed, a reset): the forecast is extended to the horizon's last grid sample and
    returns, rather than waiting for a sample the grid does not have."""
    model = ValveModel(ValveParams())
    traj = simulate_rodas(model, table_flow([0.0, 1.0], [40 * LPM, 40 * LPM]), 0.2,
                          rate_hz=OUTPUT_RATE_HZ)
    rows = np.column_stack([traj.t, traj.y, traj.q])
    fc = Forecaster(model, MonitorConfig(), OUTPUT_RATE_HZ)
    fc.push(rows[:BLOCK])
    for k in range(2, 6):                            # 0.3 and then 0.45 of a sample late
        shifted = rows[:k * BLOCK].copy()
        shifted[:, 0] += (0.3 if k % 2 else 0.45) / OUTPUT_RATE_HZ
        assert fc.push(shifted) == []
    assert fc.stats.runs == 5 and fc.stats.failed == 0 and fc.stats.restarts == 1   # kept
    assert fc._t[-1] <= shifted[-1, 0] + MonitorConfig().forecast_horizon
