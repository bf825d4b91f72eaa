"""A node whose clean-up hangs (Fast DDS's teardown, at random) is ended by its watchdog
with an exit status that says so, after printing where it hung."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest
from conftest import REPO
from valve_twin.nodes._spin import CLEANUP_TIMEOUT_S, cleanup_timed_out

HANGING_NODE = """
import time
from rclpy.node import Node
from valve_twin.nodes._spin import NodeStopRequest, run_node

class HangsInCleanUp(Node):
    def __init__(self):
        super().__init__('hangs_in_clean_up')
        self.create_timer(0.2, self.stop)

    def stop(self):
        raise NodeStopRequest('done', exit_code=0)      # the node's work is over

    def destroy_node(self):
        time.sleep(120.0)                               # the teardown that never returns

raise SystemExit(run_node(HangsInCleanUp, ['x'], doc='', name='hangs'))
"""


def test_a_node_hung_in_its_clean_up_is_ended_by_its_watchdog():
    started = time.monotonic()
    proc = subprocess.run([sys.executable, '-c', HANGING_NODE], cwd=REPO, capture_output=True,
                          text=True, timeout=60)
    elapsed = time.monotonic() - started
    assert cleanup_timed_out(proc.returncode), (proc.returncode, proc.stderr)
    assert CLEANUP_TIMEOUT_S < elapsed < CLEANUP_TIMEOUT_S + 20.0
    assert 'destroy_node' in proc.stderr               # faulthandler's dump: where it hung
    assert not cleanup_timed_out(0) and not cleanup_timed_out(1) and not cleanup_timed_out(-9)


BUILDING_NODE = """
import os, signal, sys, time
from rclpy.node import Node
from valve_twin.nodes._spin import run_node

class BuildsForAMinute(Node):
    def __init__(self):
        super().__init__('builds_for_a_minute')
        print('building', flush=True)
        try:
            os.kill(os.getpid(), getattr(signal, sys.argv[1]))
            time.sleep(60.0)            # a cold numba compile
        except KeyboardInterrupt:
            print('interrupted the build', flush=True)
            time.sleep(60.0)
        print('built', flush=True)

raise SystemExit(run_node(BuildsForAMinute, ['x'], doc='', name='builds'))
"""


@pytest.mark.parametrize('signame', ['SIGINT', 'SIGTERM'])
def test_a_stop_signal_while_the_node_is_built_ends_the_process_at_once(signame):
    """A KeyboardInterrupt raised into numba's compile can leave llvmlite objects
    half-built (a finalizer's traceback, a SIGSEGV). A stop signal during the build ends
    the process in its handler, with status 0, without raising into the build."""
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, '-c', BUILDING_NODE, signame], cwd=REPO,
                          capture_output=True, text=True, timeout=50)
    assert proc.returncode == 0, proc.stderr
    assert 'building' in proc.stdout
    assert 'interrupted the build' not in proc.stdout and 'built' not in proc.stdout
    assert 'Traceback' not in proc.stderr
    assert time.monotonic() - t0 < 30.0


SWALLOWED_STOP_NODE = """
import os, signal, sys, time
from rclpy.node import Node
from valve_twin.nodes._spin import run_node

SIGNAL = sys.argv[1] == 'signal'

class TakesAMessage(Node):
    def __init__(self):
        super().__init__('takes_a_message')
        self.create_timer(0.2, self.take)

    def take(self):
        # what rclpy's pybind11 take_message does with a Ctrl-C that lands while it converts
        # its arguments: the KeyboardInterrupt becomes this RuntimeError
        try:
            if SIGNAL:
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(5.0)
        except KeyboardInterrupt:
            pass
        raise RuntimeError("Unable to convert call argument '0' to Python object")

raise SystemExit(run_node(TakesAMessage, ['x'], doc='', name='takes'))
"""


def test_a_stop_that_rclpy_turns_into_a_runtime_error_is_a_clean_stop():
    """A SIGINT that lands while rclpy's executor takes a message surfaces as a
    RuntimeError ('Unable to convert call argument'). After a stop signal it is a clean
    stop; without one it stays an error."""
    stopped = subprocess.run([sys.executable, '-c', SWALLOWED_STOP_NODE, 'signal'], cwd=REPO,
                             capture_output=True, text=True, timeout=60)
    assert stopped.returncode == 0, stopped.stderr
    assert 'Traceback' not in stopped.stderr
    failed = subprocess.run([sys.executable, '-c', SWALLOWED_STOP_NODE, 'no-signal'], cwd=REPO,
                            capture_output=True, text=True, timeout=60)
    assert failed.returncode == 1, failed.stderr
    assert 'Unable to convert call argument' in failed.stderr
