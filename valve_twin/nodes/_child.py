"""Entry of a node process started by `valve-twin up`: `python -m valve_twin.nodes._child
MODULE --ros-args ...`.

A node stopped while it is still importing (numba, rclpy: a few seconds, more on a slow
or busy machine) would print a KeyboardInterrupt traceback; until the node's own signal
handling takes over, SIGINT and SIGTERM end the process at once, quietly, with status 0:
the clean stop it is, the status `run_node` gives a node stopped once it runs (a Ctrl-C
that reached the graph while one node was still importing made `up` report it as a
crash, 128 + 2). `os._exit`, not `sys.exit`: a SystemExit raised inside an extension module's
initialisation turns into an ImportError, which a library's `try: import ... except
ImportError` fallback can swallow, leaving a node running whose launcher is gone (seen on
CI). Nothing needs cleaning up before the node has started.
"""

from __future__ import annotations

import atexit
import importlib
import os
import signal
import sys


def _quiet_exit(_signum, _frame) -> None:
    for stream in (sys.stdout, sys.stderr):     # what was printed (up's summary) stays
        try:
            stream.flush()
        except (OSError, RuntimeError, ValueError):
            pass
    os._exit(0)


def _ignore_stops() -> None:
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)


def stop_quietly() -> None:
    """Until the command installs its own handlers, and again once they are restored:
    SIGINT and SIGTERM end this process at once, quietly, with status 0 (`valve-twin up`
    while it imports and checks its options: nothing has started that needs stopping; a
    KeyboardInterrupt raised into an import printed a traceback and exited -2). At exit
    both are ignored: the interpreter's exit resets Python handlers to the default action,
    and a SIGINT then ended a run that had finished cleanly with -2."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _quiet_exit)
    atexit.register(_ignore_stops)


def main() -> int:
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _quiet_exit)
    module = importlib.import_module(f'valve_twin.nodes.{sys.argv[1]}')
    # still quiet until run_node installs its own handlers, first thing it does (a
    # KeyboardInterrupt in between ended a node with a traceback and -2: 1 in 23 Ctrl-Cs)
    return module.main([sys.argv[0], *sys.argv[2:]])


if __name__ == '__main__':
    sys.exit(main())
