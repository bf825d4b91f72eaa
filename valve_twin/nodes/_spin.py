"""Run one node as a process: help, localhost discovery, spin, clean shutdown, exit code."""

from __future__ import annotations

import faulthandler
import os
import signal
import sys
from typing import Callable

import rclpy
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node

from valve_twin.errors import ParameterError


CLEANUP_TIMEOUT_S = 5.0
CLEANUP_TIMEOUT_SIGNAL = signal.SIGALRM   # ends a process whose clean-up hangs: its exit
                                          # status is -SIGALRM, not a crash's


class NodeStopRequest(Exception):  # noqa: N818 (a request, not an error)
    """Raised by a node's callback to end the process with a message and an exit status."""

    def __init__(self, message: str, exit_code: int = 1) -> None:
        super().__init__(message)
        self.exit_code = exit_code


_STOPS_RECEIVED: list[int] = []    # the stop signals this process has received
_BUILDING: list[bool] = [False]    # whether run_node is building its node


def _stop_like_ctrl_c(signum, _frame) -> None:
    """SIGINT, and SIGTERM as SIGINT (rclpy alone only shuts the context down).

    While the node is being built (numba loading or compiling its kernels: seconds, a
    minute on a cold cache) the process ends here, at once, with the clean stop's status
    0: nothing is built yet that needs closing (stdout and stderr are flushed). An
    exception raised into the compile instead could land inside numba's calls of
    llvmlite and leave its objects half-built: the compile went on for up to a minute
    where it landed in a C callback, their finalizers printed tracebacks, and one
    fresh-clone CI run's sim crashed with SIGSEGV. Once built: KeyboardInterrupt, which
    ends rclpy's spin. Recorded for `_swallowed_stop`."""
    _STOPS_RECEIVED.append(signum)
    if _BUILDING[0]:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, RuntimeError, ValueError):    # a write this signal interrupted
                pass
        os._exit(0)
    raise KeyboardInterrupt


def _swallowed_stop(exc: RuntimeError) -> bool:
    """Whether exc is a Ctrl-C/SIGTERM that a pybind11 call of rclpy turned into a
    RuntimeError: a KeyboardInterrupt raised while rclpy converts its arguments (the
    executor taking a message, at the very end of a run) surfaces as "Unable to convert
    call argument ..." instead. Only after a stop signal: otherwise it is a real error."""
    return bool(_STOPS_RECEIVED) and 'Unable to convert call argument' in str(exc)


def _shut_down(_signum, _frame) -> None:
    """SIGINT/SIGTERM once the node spins: stop the loop, no exception mid-callback (the
    recorder must never be interrupted half-way through writing a chunk)."""
    rclpy.try_shutdown()


def _spin(node: Node, events: bool) -> None:
    if not events:
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        executor.spin()
        return
    executor = EventsExecutor()     # 4-8x less overhead per callback; its spin() is broken
    executor.add_node(node)         # in these wheels (runs nothing, ignores signals): poll
    for sig in (signal.SIGINT, signal.SIGTERM):   # from now on a signal ends the loop
        signal.signal(sig, _shut_down)            # between callbacks, never inside one
    while rclpy.ok():
        try:
            executor.spin_once(timeout_sec=0.1)
        except _rclpy.InvalidHandle:
            if rclpy.ok():
                raise
            break     # the signal landed between two callbacks of one spin_once: the next
            #           one (a timer) met an entity already being destroyed: a clean stop


def run_node(factory: Callable[[], Node], argv: list[str], *, doc: str, name: str,
             events: bool = False) -> int:
    """Spin factory() until Ctrl-C/SIGTERM; 0 on a clean stop, 2 on an invalid parameter.

    events=True spins rclpy's EventsExecutor (for nodes that take thousands of messages/s);
    once it spins, a signal ends the loop between callbacks rather than raising in one.

    `--help` (without --ros-args) prints doc. DDS discovery stays on localhost unless
    ROS_AUTOMATIC_DISCOVERY_RANGE says otherwise.
    """
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if any(a in ('-h', '--help') for a in argv[1:]) and '--ros-args' not in argv:
        print(doc)
        print(f'usage: ros2 run valve_twin {name} [--ros-args -p name:=value '
              '--params-file FILE]')
        return 0
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _stop_like_ctrl_c)         # rclpy.init chains to it
    faulthandler.register(signal.SIGUSR1, all_threads=True)   # `kill -USR1`: where it is
    rclpy.init(args=argv)
    node = None
    try:
        _BUILDING[0] = True
        try:
            node = factory()
        finally:
            _BUILDING[0] = False
        _spin(node, events)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except _rclpy.RCLError:
        if rclpy.ok():
            raise
        return 0           # a signal shut the context down while the node was being built
    except RuntimeError as exc:
        if not _swallowed_stop(exc):
            raise
    except (ParameterError, InvalidParameterValueException) as exc:
        print(f'valve_twin {name}: invalid parameter: {exc}', file=sys.stderr)
        return 2
    except NodeStopRequest as exc:
        print(f'valve_twin {name}: {exc}', file=sys.stderr)
        return exc.exit_code
    finally:
        # Fast DDS can spin forever in destroy_participant (DomainParticipant::set_listener)
        # when a peer vanished a moment before (a SIGKILLed launcher, or at random at the
        # end of a run): watchdogs that need no GIL print where it hangs (faulthandler's
        # thread) and then end the process (SIGALRM's default action, in the kernel), with
        # an exit status that says so (`cleanup_timed_out`).
        signal.signal(CLEANUP_TIMEOUT_SIGNAL, signal.SIG_DFL)
        faulthandler.dump_traceback_later(CLEANUP_TIMEOUT_S, exit=False)
        signal.setitimer(signal.ITIMER_REAL, CLEANUP_TIMEOUT_S + 0.5)
        try:
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0.0)
            faulthandler.cancel_dump_traceback_later()
    return 0


def cleanup_timed_out(returncode: int | None) -> bool:
    """Whether a node process's exit status is that of its clean-up watchdog: it stopped
    when asked, and then hung in the middleware's teardown (`run_node`)."""
    return returncode == -CLEANUP_TIMEOUT_SIGNAL
