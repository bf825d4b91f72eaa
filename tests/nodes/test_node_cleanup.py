"""A node whose clean-up hangs (Fast DDS's teardown, at random) is ended by its watchdog
with an exit status that says so, after printing where it hung."""

from __future__ import annotations

import subprocess
import sys
import time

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


def test_a_stop_swallowed_by_a_callback_while_building_ends_the_process_at_once():
    """A Ctrl-C that lands in a C callback during the node's build (numba compiling)
    reaches run_node's unraisable hook only: it must end the process with status 0 then,
    not let the compile run on for up to a minute."""
    code = ('import types\n'
            'from valve_twin.nodes._spin import _interrupt_while_building\n'
            '_interrupt_while_building(types.SimpleNamespace(exc_value=KeyboardInterrupt()))\n'
            'print("the build went on")\n')
    proc = subprocess.run([sys.executable, '-c', code], cwd=REPO, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert 'the build went on' not in proc.stdout


def test_a_finalizer_error_after_a_stop_signal_is_not_printed_and_before_one_it_is():
    """The fresh-clone CI failure of test_a_node_still_compiling_stops_at_once_on_a_signal
    in session 11: the SIGINT left an llvmlite object half-built, and its __del__ printed
    an AttributeError traceback through the build's unraisable hook."""
    code = ('import sys\n'
            'from valve_twin.nodes import _spin\n'
            'class HalfBuilt:\n'
            '    def __del__(self):\n'
            '        self._ptr\n'
            'sys.unraisablehook = _spin._interrupt_while_building\n'
            'if sys.argv[1] == "stopped":\n'
            '    _spin._STOPS_RECEIVED.append(2)\n'
            'HalfBuilt()\n'
            'print("went on")\n')
    for case, printed in (('stopped', False), ('running', True)):
        proc = subprocess.run([sys.executable, '-c', code, case], cwd=REPO,
                              capture_output=True, text=True, timeout=60)
        assert proc.returncode == 0 and 'went on' in proc.stdout, proc.stderr
        assert ('_ptr' in proc.stderr) == printed, (case, proc.stderr)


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
    """The CI failure of test_up_monitor_raises_the_chatter_alarm_of_a_chattering_valve in
    session 9: `up` stopped the monitor with SIGINT while the executor took a message, and
    the monitor exited 1 with that RuntimeError. After a stop signal it is a clean stop;
    without one it stays an error."""
    stopped = subprocess.run([sys.executable, '-c', SWALLOWED_STOP_NODE, 'signal'], cwd=REPO,
                             capture_output=True, text=True, timeout=60)
    assert stopped.returncode == 0, stopped.stderr
    assert 'Traceback' not in stopped.stderr
    failed = subprocess.run([sys.executable, '-c', SWALLOWED_STOP_NODE, 'no-signal'], cwd=REPO,
                            capture_output=True, text=True, timeout=60)
    assert failed.returncode == 1, failed.stderr
    assert 'Unable to convert call argument' in failed.stderr
