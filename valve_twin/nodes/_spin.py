"""Run one node as a process: help, DDS settings (loopback), spin, clean shutdown, exit code."""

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
from rclpy.signals import SignalHandlerOptions

from valve_twin.errors import ParameterError
from valve_twin.nodes import _dds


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
    fresh-clone CI run's sim crashed with SIGSEGV. Once built and before the spin loop
    takes over (`_note_stop`): KeyboardInterrupt. Recorded for `_swallowed_stop`."""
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


def _note_stop(signum, _frame) -> None:
    """SIGINT/SIGTERM once the node is built: noted; the spin loop ends after the callback
    that runs now (never an exception inside one: the recorder is never interrupted
    half-way through writing a chunk), and the clean-up that follows is never interrupted
    either (a second signal, or the launcher's SIGTERM after its SIGINT, changes nothing:
    a clean-up that hangs ends by its watchdog)."""
    _STOPS_RECEIVED.append(signum)


def _spin(node: Node, events: bool, executors: list) -> None:
    """Spin until a stop signal, between callbacks. rclpy's own signal handlers are off
    (`run_node`): they shut the context down from a signal, which destroyed the node under
    a callback still queued in the executor (the recorder's timer then published through a
    destroyed publisher: "cannot use Destroyable because destruction was requested")."""
    # EventsExecutor: 4-8x less overhead per callback; its spin() is broken in these
    # wheels (runs nothing, ignores signals): both are polled
    executor = EventsExecutor() if events else SingleThreadedExecutor()
    executors.append(executor)
    executor.add_node(node)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _note_stop)
    while rclpy.ok() and not _STOPS_RECEIVED:
        executor.spin_once(timeout_sec=0.1)


def run_node(factory: Callable[[], Node], argv: list[str], *, doc: str, name: str,
             events: bool = False) -> int:
    """Spin factory() until Ctrl-C/SIGTERM; 0 on a clean stop, 2 on an invalid parameter.

    events=True spins rclpy's EventsExecutor (for nodes that take thousands of messages/s);
    once it spins, a signal ends the loop between callbacks rather than raising in one.

    `--help` (without --ros-args) prints doc. DDS stays on loopback unless
    VALVE_TWIN_NETWORK=1 or the user's own FASTDDS_DEFAULT_PROFILES_FILE says otherwise
    (`_dds`).
    """
    _dds.apply()
    if any(a in ('-h', '--help') for a in argv[1:]) and '--ros-args' not in argv:
        print(doc)
        print(f'usage: ros2 run valve_twin {name} [--ros-args -p name:=value '
              '--params-file FILE]')
        return 0
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _stop_like_ctrl_c)
    faulthandler.register(signal.SIGUSR1, all_threads=True)   # `kill -USR1`: where it is
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    executors: list = []
    try:
        _BUILDING[0] = True
        try:
            node = factory()
        finally:
            _BUILDING[0] = False
        _spin(node, events, executors)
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
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, _note_stop)
        signal.signal(CLEANUP_TIMEOUT_SIGNAL, signal.SIG_DFL)
        faulthandler.dump_traceback_later(CLEANUP_TIMEOUT_S, exit=False)
        signal.setitimer(signal.ITIMER_REAL, CLEANUP_TIMEOUT_S + 0.5)
        try:
            for executor in executors:      # nothing runs a callback of the node any more
                executor.shutdown()
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0.0)
            faulthandler.cancel_dump_traceback_later()
            # from here on a SIGINT is ignored: the interpreter's exit resets Python
            # handlers to the default action, and a late SIGINT (a second Ctrl-C, the
            # launcher repeating its stop) then killed a node that had stopped cleanly
            # (exit -2 while Fast DDS's objects were destroyed at exit)
            signal.signal(signal.SIGINT, signal.SIG_IGN)
    return 0


def cleanup_timed_out(returncode: int | None) -> bool:
    """Whether a node process's exit status is that of its clean-up watchdog: it stopped
    when asked, and then hung in the middleware's teardown (`run_node`)."""
    return returncode == -CLEANUP_TIMEOUT_SIGNAL
