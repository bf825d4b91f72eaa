"""Two twins in one graph: `valve-twin up --twin NS --twin NS` with one params file, a
chattering heavy poppet (compression) beside a quiet valve (rebound), each with its own
topics, clock, monitor and status names; neither sees the other's telemetry."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from conftest import REPO, ros_domain

VALVE_TWIN = [sys.executable, '-m', 'valve_twin.cli']
pytestmark = pytest.mark.xdist_group('live_graph')   # real-time graphs: one at a time
PARAMS = """\
/damper/compression/valve_sim:
  ros__parameters: {mass: 0.0205}
/damper/compression/valve_monitor:
  ros__parameters: {mass: 0.0205}
/damper/compression/valve_dyno:
  ros__parameters: {profile: step, q1: 0.0016667, t_step: 0.5}
/damper/rebound/valve_dyno:
  ros__parameters: {profile: constant, q: 0.000167}
"""


def test_two_twins_in_one_up_share_the_graph_without_cross_talk(tmp_path):
    params = tmp_path / 'damper.yaml'
    params.write_text(PARAMS)
    proc = subprocess.run(
        VALVE_TWIN + ['up', '--twin', '/damper/compression', '--twin', '/damper/rebound',
                      '--params', str(params), '--duration', '3', '--json',
                      '--domain-id', str(ros_domain(19))],
        cwd=REPO, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary['exit_codes'] == {'/damper/compression': 0, '/damper/rebound': 0}
    runs = {ns.rsplit('/', 1)[1]: twin for ns, twin in summary['twins'].items()}
    for name, run in runs.items():
        # one twin's stream each: another twin's blocks would show as gaps in sim time
        assert run['samples_received'] > 0 and run['telemetry_gaps'] == 0, name
        assert run['samples_lost'] == 0 and float(run['monitor']['samples_lost']) == 0, name
        assert run['monitor']['node'] == f'/damper/{name}/valve_monitor', name
        assert float(run['monitor']['samples_received']) == run['samples_received'], name
    assert [a['active'] for a in runs['compression']['alarms']][:1] == [True]
    assert runs['rebound']['alarms'] == []


@pytest.mark.parametrize('args, fragment', [
    (['--twin', 'damper'], "--twin 'damper': not a ROS namespace"),
    (['--twin', '/a', '--twin', '/a'], 'a namespace named twice'),
    (['--twin', '/a', '--record', 'run'], '--record run: not with --twin'),
])
def test_bad_twins_are_refused_before_anything_starts(args, fragment):
    proc = subprocess.run(VALVE_TWIN + ['up', *args], cwd=REPO, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 2 and fragment in proc.stderr, proc.stderr
