"""`valve-twin up` end to end: separate processes over DDS on localhost, real time, no loss."""

from __future__ import annotations

import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import ChildStderr, REPO, ros_domain

VALVE_TWIN = [sys.executable, '-m', 'valve_twin.cli']
pytestmark = pytest.mark.xdist_group('live_graph')   # real-time graphs: one at a time


def _assert_clean_exits(summary, names):
    """Every node exited 0, or stopped when asked and then hung in Fast DDS's teardown
    until its watchdog ended it (a known middleware hang, reported apart)."""
    assert set(summary['exit_codes']) == names
    for name, code in summary['exit_codes'].items():
        assert code == 0 or name in summary['cleanup_timeouts'], summary['exit_codes']


@pytest.fixture(scope='module', autouse=True)
def compiled_integrator():
    """Compile (or load) the integrator here, so the child processes find the cache."""
    from valve_twin.integrate.session import warm_up
    warm_up()


def _domain(offset: int) -> int:
    return ros_domain(offset)                    # 0-6


def test_up_runs_the_graph_in_real_time_without_losing_telemetry(context):
    """A flow step at 3 s sim time shows in the pressure; every sample arrives."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Float64MultiArray
    from valve_twin.nodes._convert import telemetry_array
    from valve_twin.nodes.sim_node import TELEMETRY_QOS

    domain = context.get_domain_id()
    listener = rclpy.create_node('test_listener', context=context)
    blocks = []
    listener.create_subscription(Float64MultiArray, '/valve/telemetry',
                                 lambda m: blocks.append(telemetry_array(m)), TELEMETRY_QOS)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(listener)
    proc = subprocess.Popen(
        VALVE_TWIN + ['up', '--duration', '6', '--json', '--domain-id', str(domain),
                      '--profile', 'step', '--dyno-set', 'q1=0.000833',
                      '--dyno-set', 't_step=3.0'],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while proc.poll() is None and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    out, err = proc.communicate(timeout=30)
    listener.destroy_node()
    assert proc.returncode == 0, err
    summary = json.loads(out)
    assert summary['samples_lost'] == 0 and summary['telemetry_gaps'] == 0
    assert summary['samples_received'] > 20000 * 5
    assert 0 < summary['rtf_achieved'] <= 1.05     # clock-locked: never ahead (a load can
    #                                             only slow it; bench/graph.py times it)
    _assert_clean_exits(summary, {'sim', 'dyno', 'monitor'})
    assert summary['alarms'] == [] and summary['monitor']['alarm'] == 'false'  # stable valve
    data = np.concatenate(blocks)
    assert np.allclose(np.diff(data[:, 0]), 1 / 20000, rtol=1e-6)
    t = data[:, 0]            # (this listener may join a little after the start)
    before, after = data[(t > 2.0) & (t < 2.95)], data[t > 3.5]
    assert before.size and after.size
    assert before[:, 3].max() < 10.0 and after[:, 3].min() > 1e3      # p [Pa] follows Q


CHATTERING = ['--set', 'pretension=30', '--profile', 'constant', '--dyno-set', 'q=0.000833']


@pytest.fixture(scope='module')
def chattering_run(tmp_path_factory):
    """One live run of a chattering valve, saved by the viz node and recorded to MCAP:
    (completed `up`, its Rerun file, its recording)."""
    folder = tmp_path_factory.mktemp('chattering')
    rrd, mcap = folder / 'up.rrd', folder / 'up.mcap'
    proc = subprocess.run(
        VALVE_TWIN + ['up', '--duration', '4', '--json', '--domain-id', str(_domain(3)),
                      *CHATTERING, '--rerun', f'save:{rrd}', '--record', str(mcap)],
        cwd=REPO, capture_output=True, text=True, timeout=180)
    return proc, rrd, mcap


def test_up_monitor_raises_the_chatter_alarm_of_a_chattering_valve(chattering_run):
    """F_0 = 30 N at a constant 50 L/min chatters at ~2.15 kHz (periodic); the viz node
    saves the run, alarm included, to a Rerun recording."""
    proc, rrd, _ = chattering_run
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert [a['active'] for a in summary['alarms']] == [True]
    figures = summary['monitor']
    assert figures['alarm'] == 'true' and figures['label'] == 'periodic'
    assert 2100.0 <= float(figures['dominant_hz']) <= 2200.0
    assert float(figures['band_pretension']) > 0.9
    _assert_clean_exits(summary, {'sim', 'dyno', 'monitor', 'viz', 'record'})
    assert str(rrd) in summary['files']
    sys.path.insert(0, str(REPO / 'tests' / 'io'))
    try:
        from test_rerun_views import read_rrd
    finally:
        sys.path.pop(0)
    series, _, rows, blueprints = read_rrd(rrd)
    t, _ = series['/signals/x']
    assert blueprints == 1 and rows['/alarms'] == 1 and rows['/chaos/lambda_1'] >= 1
    buckets = np.unique(np.floor(t * 1000.0 + 1e-9))        # the 1 kHz min/max overview
    assert t[0] == 0.0 and np.all(np.diff(t) > 0) and t.size <= 2 * buckets.size
    assert buckets.size >= summary['samples_received'] / 20 - 1   # every ms of the run


def test_the_monitor_raises_the_same_alarms_on_a_replay_as_live(chattering_run):
    """The live run's recording, replayed into a fresh monitor: the same alarms at the same
    sim times."""
    live, _, mcap = chattering_run
    assert live.returncode == 0, live.stderr
    summary = json.loads(live.stdout)
    assert summary['exit_codes']['record'] == 0 and str(mcap) in summary['files']
    proc = subprocess.run(VALVE_TWIN + ['up', '--json', *CHATTERING[:2], '--replay', str(mcap),
                                        '--domain-id', str(_domain(6))],
                          cwd=REPO, capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr
    replayed = json.loads(proc.stdout)
    assert replayed['stopped_by'] == 'end of replay' and replayed['samples_lost'] == 0
    assert replayed['alarms'] and \
        [(a['active'], a['sim_time_s']) for a in replayed['alarms']] == \
        [(a['active'], a['sim_time_s']) for a in summary['alarms']]


@pytest.mark.parametrize('sig,to_group', [(signal.SIGINT, True), (signal.SIGTERM, True),
                                           (signal.SIGINT, False), (signal.SIGTERM, False)])
def test_a_stop_signal_stops_every_child_cleanly(context, sig, to_group):
    """Ctrl-C in a terminal (SIGINT to the whole process group), SIGTERM to the group, or
    either to the launcher alone, once telemetry flows: `up` and every node exit 0, and
    nothing prints a stack."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Float64MultiArray
    from valve_twin.nodes.graph_topics import TELEMETRY_QOS

    listener = rclpy.create_node('stop_listener', context=context)
    seen = []
    listener.create_subscription(Float64MultiArray, '/valve/telemetry', seen.append,
                                 TELEMETRY_QOS)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(listener)
    proc = subprocess.Popen(VALVE_TWIN + ['up', '--json', '--domain-id',
                                          str(context.get_domain_id())],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)   # its own group, as a shell's
    try:
        deadline = time.monotonic() + 120                         # a hang guard
        while not seen and proc.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)                  # ready: telemetry flows
        assert seen, 'no telemetry'
    finally:
        listener.destroy_node()
        if proc.poll() is None:
            if to_group:
                os.killpg(proc.pid, sig)
            else:
                proc.send_signal(sig)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    summary = json.loads(out)
    assert summary['stopped_by'] == signal.Signals(sig).name
    assert summary['exit_codes'] == {'sim': 0, 'dyno': 0, 'monitor': 0}, err
    assert 'Traceback' not in err and '[FATAL]' not in err and 'Fatal Python' not in err


def _wait_until_loaded(proc: subprocess.Popen, library: str, timeout: float = 60.0) -> None:
    """Wait until the child has mapped a shared library whose path holds `library`
    (read from /proc/PID/maps): a phase of its start-up the test can see."""
    deadline = time.monotonic() + timeout
    while True:
        assert proc.poll() is None, proc.communicate()
        try:
            if library in Path(f'/proc/{proc.pid}/maps').read_text():
                return
        except OSError:
            pass
        assert time.monotonic() < deadline, f'{library} never loaded'
        time.sleep(0.02)


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_a_child_stopped_while_importing_exits_cleanly(sig):
    """A Ctrl-C that reaches the graph while a node is still importing (2-5 s) is a clean
    stop, as it is once the node runs: status 0, no traceback."""
    proc = subprocess.Popen([sys.executable, '-m', 'valve_twin.nodes._child', 'monitor_node',
                             '--ros-args', '-p', 'use_sim_time:=false'], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _wait_until_loaded(proc, '_multiarray_umath')   # numpy in; numba and rclpy to come
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert 'Traceback' not in err


def test_up_refuses_bad_options_before_starting_anything():
    for args, fragment in [(['--duration', '-1'], '--duration'),
                           (['--set', 'mass=-1'], 'mass'),
                           (['--dyno-set', 'frequency=abc'], 'frequency'),
                           (['--replay', 'missing.mcap'], 'no recording')]:
        proc = subprocess.run(VALVE_TWIN + ['up', *args], cwd=REPO, capture_output=True,
                              text=True, timeout=60)
        assert proc.returncode == 2 and fragment in proc.stderr, (args, proc.stderr)


def test_up_exits_nonzero_when_a_node_crashes():
    """A node that dies (SIGKILL here, as a segfault or the OOM killer would end it) ends
    the run: exit status 1, and the text summary names the node and its exit code."""
    import psutil
    proc = subprocess.Popen(VALVE_TWIN + ['up', '--domain-id', str(_domain(2))], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for_nodes(proc, 3)
        dyno = next(c for c in psutil.Process(proc.pid).children()
                    if 'dyno_node' in ' '.join(c.cmdline()))
        dyno.kill()
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 1, err
    assert 'stopped: a process ended; dyno exited with code -9' in out, out
    assert 'Traceback' not in err


def test_children_stop_when_the_launcher_is_killed():
    domain = str(_domain(3))
    proc = subprocess.Popen(VALVE_TWIN + ['up', '--domain-id', domain], cwd=REPO,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _wait_for_nodes(proc, 3)                # compiled; the three nodes have started
    proc.kill()
    proc.wait()
    deadline = time.monotonic() + 12      # SIGTERM now; a hung DDS clean-up ends after 5 s
    while True:
        time.sleep(0.5)
        left = subprocess.run(['pgrep', '-f', 'valve_twin.nodes'], capture_output=True,
                              text=True)
        own = [pid for pid in left.stdout.split() if _parent_was(pid, proc.pid)]
        if not own or time.monotonic() > deadline:
            break
    assert not own, f'children of the killed launcher still run: {[_cmdline(p) for p in own]}'


def _wait_for_nodes(proc, count: int) -> None:
    import psutil
    deadline = time.monotonic() + 300       # a hang guard (a compile on a cold cache)
    while True:
        assert proc.poll() is None, proc.returncode
        assert time.monotonic() < deadline, 'the nodes never started'
        try:
            nodes = [c for c in psutil.Process(proc.pid).children()
                     if 'valve_twin.nodes._child' in ' '.join(c.cmdline())]
        except psutil.Error:
            nodes = []
        if len(nodes) >= count:
            return
        time.sleep(0.1)


def _cmdline(pid: str) -> str:
    try:
        with open(f'/proc/{pid}/cmdline', 'rb') as f:
            return f'{pid}: ' + f.read().replace(b'\0', b' ').decode()
    except OSError:
        return f'{pid}: gone'


def _parent_was(pid: str, launcher_pid: int) -> bool:
    """True if pid is still a child of the launcher (its parent or, orphaned, init)."""
    try:
        with open(f'/proc/{pid}/environ', 'rb') as f:
            return b'ROS_DOMAIN_ID=' + str(_domain(3)).encode() in f.read()
    except OSError:
        return False


@pytest.mark.parametrize('signum', [signal.SIGTERM, signal.SIGINT])
def test_a_node_still_compiling_stops_at_once_on_a_signal(tmp_path, signum):
    """A cold numba cache keeps the sim node in its constructor for a minute or more;
    SIGTERM (what `up` and PR_SET_PDEATHSIG send) and Ctrl-C stop it there, within
    seconds rather than when the compile ends: status 0, no traceback."""
    env = {**os.environ, 'XDG_CACHE_HOME': str(tmp_path), 'ROS_DOMAIN_ID': str(_domain(4))}
    env.pop('NUMBA_CACHE_DIR', None)
    proc = subprocess.Popen(VALVE_TWIN + ['sim', '--ros-args', '--log-level', 'error'],
                            cwd=REPO, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        stderr = ChildStderr(proc)
        stderr.wait_for('compiling')        # its progress line, 5 s into the compile
        proc.send_signal(signum)
        proc.wait(timeout=15)               # a hang guard: the compile takes far longer
    finally:
        proc.kill()                         # never leave a compiling process behind
        proc.wait()
    err = stderr.text()
    assert proc.returncode == 0, err
    assert 'Traceback' not in err
