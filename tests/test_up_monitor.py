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
