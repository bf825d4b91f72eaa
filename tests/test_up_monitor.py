"""The monitor in the running graph, fed at real time: every sample analysed, no loss
hidden, no false alarm on the baseline valve under the dyno's default 8 Hz sine."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from conftest import REPO, ros_domain

VALVE_TWIN = [sys.executable, '-m', 'valve_twin.cli']
pytestmark = pytest.mark.xdist_group('live_graph')   # real-time graphs: one at a time
SIM_RATE = 20000.0


@pytest.fixture(scope='module', autouse=True)
def compiled():
    """Compile (or load) what the nodes use here, so the graph starts from the cache."""
    from valve_twin.core.model import ValveModel
    from valve_twin.integrate.session import warm_up
    from valve_twin.monitor.online_ftle import StreamedExponent
    warm_up()
    StreamedExponent(ValveModel()).warm_up()


def test_the_monitor_keeps_up_with_the_default_graph_and_raises_no_false_alarm():
    domain = ros_domain(17)
    proc = subprocess.run(VALVE_TWIN + ['up', '--duration', '8', '--json', '--domain-id',
                                        str(domain)],
                          cwd=REPO, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = json.loads(proc.stdout)
    mon = {k: float(v) for k, v in summary['monitor'].items()
           if k.startswith(('samples_', 'lag_ms', 'exponent_'))}
    # counted where it happens: the monitor's own figures, not the observer's
    assert mon['samples_received'] > 0.8 * 8 * SIM_RATE
    assert mon['samples_lost'] == 0 and mon['samples_skipped'] == 0
    assert mon['samples_analysed'] == mon['samples_received']
    # it keeps up: its last report (at most 0.5 s old) is within a second of sim time of
    # what the observer received by the end (a monitor at half speed is 4 s behind)
    assert mon['samples_analysed'] >= summary['samples_received'] - 1.0 * SIM_RATE
    assert mon['lag_ms_p50'] == mon['lag_ms_p50']             # measured (not nan)
    assert summary['alarms'] == [], summary['alarms']          # the baseline valve
    assert summary['samples_lost'] == 0
    # its stability margin: the baseline valve has a stable equilibrium at every flow
    margin = summary['monitor']
    assert float(margin['margin_growth_rate']) < 0
    assert float(margin['margin_distance_lpm']) == float('inf')
    assert margin['margin_multiple_equilibria'] == 'false'
    assert margin['margin_bistable'] == 'false'


def test_a_ramp_through_the_hopf_point_is_warned_live_before_the_alarm_rings():
    """F0 = 30 N loses stability below 53.6 L/min: ramped down from 100 to 20 L/min, the
    monitor's forecast (the twin run ahead over the dyno's announced ramp) warns first."""
    domain = ros_domain(21)
    proc = subprocess.run(
        VALVE_TWIN + ['up', '--duration', '1.5', '--json', '--domain-id', str(domain),
                      '--set', 'pretension=30', '--profile', 'ramp',
                      '--dyno-set', f'q0={100 / 60000}', '--dyno-set', f'q1={20 / 60000}',
                      '--dyno-set', 't_start=0.2', '--dyno-set', 't_end=0.4'],
        cwd=REPO, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = json.loads(proc.stdout)
    alarms, warnings = summary['alarms'], summary['warnings']
    assert [a['active'] for a in alarms][:1] == [True], alarms
    assert [w['active'] for w in warnings][:1] == [True], warnings
    # in sim time, at least 20 ms before the alarm (the onset lies ~18 ms before it)
    assert warnings[0]['sim_time_s'] < alarms[0]['sim_time_s'] - 0.02
    assert warnings[0]['onset_sim_time_s'] < alarms[0]['sim_time_s']
    # (the wall-clock lead is the monitor's own figure, measured where it publishes: how
    # early depends on the machine, so it is only required to be measured)
    mon = summary['monitor']
    assert float(mon['forecasts']) > 5 and float(mon['forecast_failures']) == 0
    assert float(mon['warning_lead_wall_ms']) == float(mon['warning_lead_wall_ms'])  # known
