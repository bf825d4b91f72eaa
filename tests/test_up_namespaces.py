"""Two twins in one graph: `valve-twin up --twin NS --twin NS` with one params file, a
chattering heavy poppet (compression) beside a quiet valve (rebound), each with its own
topics, clock, monitor and status names; neither sees the other's telemetry."""

from __future__ import annotations

import json
import os
import signal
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


TWINS = ('/damper/compression', '/damper/rebound')
RECORDED = ('valve/telemetry', 'valve/model')     # of each twin: what a replay needs


def test_two_twins_in_one_up_share_the_graph_without_cross_talk(tmp_path):
    """Both twins run, recorded into one bag; the compression twin's part of the bag,
    replayed into a fresh monitor of that twin, raises its alarm with the chatter."""
    params = tmp_path / 'damper.yaml'
    params.write_text(PARAMS)
    domain = str(ros_domain(19))
    env = {**os.environ, 'ROS_DOMAIN_ID': domain}
    bag = tmp_path / 'damper_bag'
    topics = ','.join(f'{ns}/{t}' for ns in TWINS for t in RECORDED)
    recorder = subprocess.Popen(VALVE_TWIN + ['record', str(bag), '--topics', topics],
                                cwd=REPO, env=env, stderr=subprocess.PIPE, text=True)
    for line in recorder.stderr:                      # subscribed: it says so, then records
        if 'recording' in line:
            break
    proc = subprocess.run(
        VALVE_TWIN + ['up', '--twin', TWINS[0], '--twin', TWINS[1], '--params', str(params),
                      '--duration', '3', '--json', '--domain-id', domain,
                      '--set', 'wait_nodes=/valve_record'],    # the bag from t = 0
        cwd=REPO, capture_output=True, text=True, timeout=300)
    recorder.send_signal(signal.SIGINT)
    recorder.communicate(timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert recorder.returncode == 0
    summary = json.loads(proc.stdout)
    assert summary['exit_codes'] == {'/damper/compression': 0, '/damper/rebound': 0}
    runs = {ns.rsplit('/', 1)[1]: twin for ns, twin in summary['twins'].items()}
    for name, run in runs.items():
        # one twin's stream each: another twin's blocks would show as gaps in sim time
        assert run['samples_received'] > 0 and run['telemetry_gaps'] == 0, name
        assert run['samples_lost'] == 0 and float(run['monitor']['samples_lost']) == 0, name
        assert run['monitor']['node'] == f'/damper/{name}/valve_monitor', name
        # a recorder listening first does not start a sim before its own monitor
        assert float(run['monitor']['samples_received']) > 0, name
    live = runs['compression']['alarms']
    assert [a['active'] for a in live][:1] == [True] and 0.5 < live[0]['sim_time_s'] < 0.6
    assert runs['rebound']['alarms'] == []
    replayed = subprocess.run(
        VALVE_TWIN + ['up', '--namespace', TWINS[0], '--replay', str(bag), '--params',
                      str(params), '--json', '--domain-id', domain],
        cwd=REPO, capture_output=True, text=True, timeout=300)
    assert replayed.returncode == 0, replayed.stderr
    again = json.loads(replayed.stdout)
    assert again['samples_lost'] == 0 and again['telemetry_gaps'] == 0
    assert again['samples_received'] >= runs['compression']['samples_received']
    # the bag holds the compression twin from t = 0: the alarm comes with the chatter
    # after the step at 0.5 s, at the live monitor's sim time
    assert [a['active'] for a in again['alarms']][:1] == [True]
    assert again['alarms'][0]['sim_time_s'] == pytest.approx(live[0]['sim_time_s'], abs=1e-9)


@pytest.mark.parametrize('args, fragment', [
    (['--twin', 'damper'], "--twin 'damper': not a ROS namespace"),
    (['--twin', '/a', '--twin', '/a'], 'a namespace named twice'),
    (['--twin', '/a', '--record', 'run'], '--record run: not with --twin'),
])
def test_bad_twins_are_refused_before_anything_starts(args, fragment):
    proc = subprocess.run(VALVE_TWIN + ['up', *args], cwd=REPO, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 2 and fragment in proc.stderr, proc.stderr
