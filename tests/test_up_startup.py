"""`valve-twin up`'s start-up: numba's code compiled before any node starts; why a run
stopped, in the text summary."""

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


def _cold_env(tmp_path) -> dict[str, str]:
    """An empty numba cache: what a fresh install, or an update of the sources, has."""
    return {**os.environ, 'NUMBA_CACHE_DIR': str(tmp_path / 'numba'),
            'ROS_DOMAIN_ID': str(ros_domain(7))}


def test_a_stop_while_compiling_ends_up_at_once_and_cleanly(tmp_path):
    """Ctrl-C (SIGINT to the group) once `up` says it compiles: the compile processes end,
    no node was started, `up` exits 0 with the reason, and nothing prints a stack."""
    proc = subprocess.Popen(VALVE_TWIN + ['up', '--json'], cwd=REPO, env=_cold_env(tmp_path),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    lines = []
    try:
        for line in proc.stderr:                 # ready: the first progress line
            lines.append(line)
            if 'compiling' in line:
                break
        assert any('first run' in line for line in lines), lines
        os.killpg(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 0, err
    summary = json.loads(out)
    assert summary['stopped_by'] == 'SIGINT' and summary['exit_codes'] == {}
    assert set(summary['compile_exit_codes']) == {'sim', 'monitor'}
    assert not summary['crashed']
    assert 'Traceback' not in err


def test_the_text_summary_says_why_the_run_stopped_and_who_crashed():
    from valve_twin.cli.up_cmd import _stop_reason
    crashed = {'stopped_by': 'crash', 'crashed': {'sim': 2}, 'cleanup_timeouts': [],
               'exit_codes': {'sim': 2, 'dyno': 0, 'monitor': -15}}
    text = _stop_reason(crashed)
    assert 'a process ended' in text and 'sim exited with code 2' in text
    assert 'monitor (-15)' in text and 'dyno' not in text
    timeout = {'stopped_by': 'startup timeout', 'cleanup_timeouts': [],
               'crashed': {'sim': 'no telemetry within 120 s of the start'},
               'exit_codes': {'sim': 0, 'dyno': 0, 'monitor': 0}}
    assert 'start-up timed out' in _stop_reason(timeout)
    assert 'no telemetry within 120 s' in _stop_reason(timeout)
    assert _stop_reason({'stopped_by': 'SIGINT', 'crashed': None, 'cleanup_timeouts': [],
                         'exit_codes': {'sim': 0}}) == 'stopped: SIGINT'
