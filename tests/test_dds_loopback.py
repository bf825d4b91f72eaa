"""The graph's DDS stays on this machine: the socket table of its processes (psutil)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import psutil
import pytest

from conftest import REPO
from valve_twin.nodes import _dds

VALVE_TWIN = [sys.executable, '-m', 'valve_twin.cli']
pytestmark = pytest.mark.xdist_group('live_graph')   # real-time graphs: one at a time
LOOPBACK = {'127.0.0.1', '::1'}
HANG_GUARD_S = 120.0


def _bound_addresses(pid: int) -> dict[str, set[str]]:
    """Local addresses of the inet sockets of pid and its children, by process name."""
    out: dict[str, set[str]] = {}
    root = psutil.Process(pid)
    for proc in [root, *root.children(recursive=True)]:
        try:
            name = ' '.join(proc.cmdline()[2:4]) or str(proc.pid)
            out[name] = {c.laddr.ip for c in proc.net_connections(kind='inet') if c.laddr}
        except psutil.Error:
            pass
    return out


def _has_other_interface() -> bool:
    return any(a.address not in LOOPBACK for addrs in psutil.net_if_addrs().values()
               for a in addrs if a.family.name in ('AF_INET', 'AF_INET6'))


def _wait_until(condition, proc, what: str) -> None:
    deadline = time.monotonic() + HANG_GUARD_S
    while not condition():
        assert proc.poll() is None, f'exited ({proc.returncode}) before {what}'
        assert time.monotonic() < deadline, f'no {what} within {HANG_GUARD_S} s'
        time.sleep(0.1)


def _node_alone(context, env_extra: dict[str, str]):
    """`valve-twin dyno` (no compile) on the context's domain; returns it once the test's
    own participant (rmw's default LOCALHOST set-up, as a `ros2` tool has) discovers it."""
    import rclpy
    env = {**os.environ, 'ROS_DOMAIN_ID': str(context.get_domain_id()), **env_extra}
    for name in ('FASTDDS_DEFAULT_PROFILES_FILE', 'VALVE_TWIN_DDS_PROFILE'):
        env.pop(name, None)
    proc = subprocess.Popen(VALVE_TWIN + ['dyno'], cwd=REPO, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    probe = rclpy.create_node('socket_probe', context=context)
    try:
        _wait_until(lambda: 'valve_dyno' in probe.get_node_names(), proc, 'discovery')
    except BaseException:
        proc.kill()
        proc.wait()
        raise
    finally:
        probe.destroy_node()
    return proc


def _stop(proc) -> str:
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    return err


def test_a_node_started_alone_listens_on_loopback_only(context):
    """Every socket of a node (DDS discovery and data) is bound to 127.0.0.1; a ROS 2
    process of this machine with rmw's default settings still finds it."""
    proc = _node_alone(context, {})
    try:
        bound = _bound_addresses(proc.pid)
    finally:
        _stop(proc)
    addresses = set().union(*bound.values())
    assert addresses, bound                       # DDS has its sockets by discovery time
    assert addresses <= LOOPBACK, bound


@pytest.mark.skipif(not _has_other_interface(), reason='no interface besides loopback')
def test_the_network_switch_opens_dds_to_every_interface(context):
    proc = _node_alone(context, {'VALVE_TWIN_NETWORK': '1'})
    try:
        bound = _bound_addresses(proc.pid)
    finally:
        _stop(proc)
    assert set().union(*bound.values()) - LOOPBACK, bound


def test_the_graph_listens_on_loopback_only(context):
    """`up`: the launcher's observer and every node, while telemetry flows."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Float64MultiArray
    from valve_twin.nodes.graph_topics import TELEMETRY, TELEMETRY_QOS

    listener = rclpy.create_node('socket_listener', context=context)
    seen = []
    listener.create_subscription(Float64MultiArray, TELEMETRY, seen.append,
                                 TELEMETRY_QOS)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(listener)
    env = dict(os.environ)
    env.pop('FASTDDS_DEFAULT_PROFILES_FILE', None)
    proc = subprocess.Popen(VALVE_TWIN + ['up', '--json', '--domain-id',
                                          str(context.get_domain_id())],
                            cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        deadline = time.monotonic() + HANG_GUARD_S
        while not seen and proc.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert seen, 'no telemetry'
        bound = _bound_addresses(proc.pid)
    finally:
        listener.destroy_node()
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    assert {'sim', 'dyno', 'monitor'} <= set(json.loads(out)['exit_codes'])
    named = {k: v for k, v in bound.items() if v}
    assert len(named) >= 4, bound                 # the launcher and its three nodes
    assert set().union(*bound.values()) <= LOOPBACK, bound


def test_dds_settings_loopback_by_default_and_the_users_profile_wins(tmp_path):
    env = _dds.dds_environment({})
    assert env['FASTDDS_DEFAULT_PROFILES_FILE'] == str(_dds.LOOPBACK_PROFILE)
    assert _dds.LOOPBACK_PROFILE.is_file()
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SYSTEM_DEFAULT'    # not LOCALHOST:
    assert env['RMW_FASTRTPS_PUBLICATION_MODE'] == 'ASYNCHRONOUS'      # it replaces it
    assert _dds.dds_environment(env) == env                           # a child: the same
    network = _dds.dds_environment(env, network=True)
    assert 'FASTDDS_DEFAULT_PROFILES_FILE' not in network
    assert network['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET'
    assert _dds.dds_environment({'VALVE_TWIN_NETWORK': '1'}) == _dds.dds_environment(
        {}, network=True)
    own = str(tmp_path / 'mine.xml')
    for network in (None, True, False):
        mine = _dds.dds_environment({'FASTDDS_DEFAULT_PROFILES_FILE': own}, network)
        assert mine['FASTDDS_DEFAULT_PROFILES_FILE'] == own
    kept = _dds.dds_environment({'RMW_FASTRTPS_PUBLICATION_MODE': 'SYNCHRONOUS',
                                 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'OFF'})
    assert kept['RMW_FASTRTPS_PUBLICATION_MODE'] == 'SYNCHRONOUS'
    assert kept['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'OFF'
