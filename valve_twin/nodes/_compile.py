"""Compile (or load from numba's cache) what the graph's nodes compile when they start:
`python -m valve_twin.nodes._compile [sim] [monitor]` (both by default, side by side).

`valve-twin up` runs one such process per part before it starts the nodes (and `make run`
before everything), so that no node compiles while the graph waits for it: on a fresh
install or after an update of the compiled sources the sim's integrator takes a minute or
two on a small machine, the monitor's tangent integrator about as long; afterwards both
load from the cache in about a second. A line on stderr says what is compiled, and every
PROGRESS_PERIOD seconds how long it has taken so far.

numba writes a compiled function to its cache when it is finished (to a temporary file,
then renamed; the index after the data): a compile that is killed leaves nothing
half-written, only functions finished before it (for the sim's integrator, none until
its last seconds), so the next run compiles as a first run does, never slower. No ROS
import.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time

PROGRESS_PERIOD = 10.0         # [s] between two progress lines
QUIET_S = 5.0                  # [s] a load from the cache says nothing if it is this quick
PARTS = {'sim': "the sim's valve integrator", 'monitor': "the monitor's tangent integrator"}


def _compile(part: str) -> None:
    import valve_twin._numba_cache  # noqa: F401  (the cache folder, before numba compiles)
    if part == 'sim':
        from valve_twin.integrate.session import warm_up
        warm_up()
    else:
        from valve_twin.core.model import ValveModel
        from valve_twin.monitor.online_ftle import StreamedExponent
        StreamedExponent(ValveModel()).warm_up()


def _say(text: str) -> None:
    try:
        print(f'valve-twin: {text}', file=sys.stderr, flush=True)
    except (OSError, ValueError):
        pass


def compile_part(part: str) -> float:
    """Compile or load one part (PARTS) with progress lines on stderr; seconds taken."""
    what = PARTS[part]
    done = threading.Event()
    t0 = time.monotonic()

    said = []

    def progress() -> None:
        if done.wait(QUIET_S):
            return
        said.append(True)
        _say(f'compiling {what} (numba; first run after an install or update only, then '
             'cached) ...')
        while not done.wait(PROGRESS_PERIOD):
            _say(f'compiling {what}: {time.monotonic() - t0:.0f} s so far')

    thread = threading.Thread(target=progress, daemon=True)
    thread.start()
    try:
        _compile(part)
    finally:
        done.set()
    elapsed = time.monotonic() - t0
    thread.join()
    if said:
        _say(f'compiled {what} in {elapsed:.0f} s')
    return elapsed


def main(argv: list[str] | None = None) -> int:
    for sig in (signal.SIGINT, signal.SIGTERM):   # a stop: at once, quietly (`make run`'s
        signal.signal(sig, signal.SIG_DFL)        # Ctrl-C); the cache stays consistent
    parts = (sys.argv[1:] if argv is None else argv) or list(PARTS)
    unknown = [p for p in parts if p not in PARTS]
    if unknown:
        print(f'valve_twin.nodes._compile: unknown part {unknown[0]!r} (choose from '
              f'{", ".join(PARTS)})', file=sys.stderr)
        return 2
    if len(parts) == 1:
        compile_part(parts[0])
        return 0
    procs = [subprocess.Popen([sys.executable, '-m', 'valve_twin.nodes._compile', part])
             for part in parts]              # side by side: one core each
    codes = [proc.wait() for proc in procs]
    return next((code for code in codes if code), 0)


if __name__ == '__main__':
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)          # (no interpreter teardown of numba's/LLVM's objects to wait on)
