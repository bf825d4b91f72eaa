"""Two twins in one graph: `valve-twin up --namespace` twice on one ROS domain, a
chattering heavy poppet beside a quiet valve, each with its own topics, clock, monitor
and status names; neither sees the other's telemetry."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from conftest import REPO, ros_domain

VALVE_TWIN = [sys.executable, '-m', 'valve_twin.cli']
pytestmark = pytest.mark.xdist_group('live_graph')   # real-time graphs: one at a time


@pytest.fixture(scope='module', autouse=True)
def compiled():
    """Compile (or load) what the nodes use here, so both graphs start from the cache."""
    from valve_twin.core.model import ValveModel
    from valve_twin.integrate.session import warm_up
    from valve_twin.monitor.online_ftle import StreamedExponent
    warm_up()
    StreamedExponent(ValveModel()).warm_up()


def test_two_namespaced_twins_share_a_domain_without_cross_talk():
    domain = str(ros_domain(19))
    heavy = subprocess.Popen(
        VALVE_TWIN + ['up', '--namespace', '/damper/compression', '--duration', '3', '--json',
                      '--domain-id', domain, '--set', 'mass=0.0205', '--profile', 'step',
                      '--dyno-set', 'q1=0.0016667', '--dyno-set', 't_step=0.5'],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    quiet = subprocess.run(
        VALVE_TWIN + ['up', '--namespace', '/damper/rebound', '--duration', '3', '--json',
                      '--domain-id', domain, '--profile', 'constant', '--dyno-set', 'q=0.000167'],
        cwd=REPO, capture_output=True, text=True, timeout=300)
    out, err = heavy.communicate(timeout=300)
    assert heavy.returncode == 0, err
    assert quiet.returncode == 0, quiet.stderr
    runs = {'compression': json.loads(out), 'rebound': json.loads(quiet.stdout)}
    for name, run in runs.items():
        # one twin's stream each: another twin's blocks would show as gaps in sim time
        assert run['samples_received'] > 0 and run['telemetry_gaps'] == 0, name
        assert run['samples_lost'] == 0 and float(run['monitor']['samples_lost']) == 0, name
        assert run['monitor']['node'] == f'/damper/{name}/valve_monitor', name
        assert float(run['monitor']['samples_received']) == run['samples_received'], name
    assert [a['active'] for a in runs['compression']['alarms']][:1] == [True]
    assert runs['rebound']['alarms'] == []
