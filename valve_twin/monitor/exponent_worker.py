"""Where the monitor's finite-time exponent estimates run: at once, or on a worker thread.

Pure module (threading). An estimate integrates the valve with deviation vectors over a
window of the streamed orbit: milliseconds to seconds of CPU, far more than the detector
needs per block. Offline (validation, the sample recording) `InlineEstimator` runs each
job at once, so results are deterministic. Live, `ThreadedEstimator` runs one job at a
time on a worker thread (the compiled tangent integrator releases the GIL), within a CPU
budget: after a job that took c CPU seconds the worker accepts the next one only
c (1 / budget - 1) seconds later, so estimates take at most `budget` of one core on
average. A job offered while the worker is busy or resting is refused and counted as a
skipped window: the telemetry callback never waits for an estimate.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from typing import Any, Callable


@dataclasses.dataclass
class EstimatorStats:
    """Estimates done, windows skipped (busy or over budget), CPU seconds spent."""

    done: int = 0
    skipped: int = 0
    failed: int = 0
    cpu_s: float = 0.0
    last_cpu_s: float = math.nan


@dataclasses.dataclass(frozen=True)
class Outcome:
    """What a job returned (`value`) or raised (`error`), with the job's tag."""

    tag: Any
    value: Any = None
    error: BaseException | None = None


class InlineEstimator:
    """Runs every job at once, in the caller's thread (offline, deterministic)."""

    def __init__(self) -> None:
        self.stats = EstimatorStats()
        self._outcomes: list[Outcome] = []

    def submit(self, tag: Any, job: Callable[[], Any]) -> bool:
        cpu0 = time.thread_time()
        self._outcomes.append(_run(tag, job, self.stats))
        self.stats.last_cpu_s = time.thread_time() - cpu0
        self.stats.cpu_s += self.stats.last_cpu_s
        return True

    def collect(self) -> list[Outcome]:
        out, self._outcomes = self._outcomes, []
        return out

    @property
    def busy(self) -> bool:
        return False

    def close(self) -> None:
        pass


class ThreadedEstimator:
    """One worker thread, one job at a time, at most `budget` of a core on average."""

    def __init__(self, budget: float) -> None:
        if not 0 < budget <= 1:
            raise ValueError(f'budget = {budget} (share of a core) must lie in (0, 1]')
        self.budget = float(budget)
        self.stats = EstimatorStats()
        self._lock = threading.Condition()
        self._job: tuple[Any, Callable[[], Any]] | None = None
        self._running = False
        self._outcomes: list[Outcome] = []
        self._rest_until = 0.0           # time.monotonic() before which jobs are refused
        self._closed = False
        self._thread = threading.Thread(target=self._work, name='exponent-worker',
                                        daemon=True)
        self._thread.start()

    @property
    def busy(self) -> bool:
        with self._lock:
            return self._job is not None or self._running

    def submit(self, tag: Any, job: Callable[[], Any]) -> bool:
        """Queue job (a callable); False, counted as skipped, if busy or resting."""
        with self._lock:
            if self._closed or self._job is not None or self._running or \
                    time.monotonic() < self._rest_until:
                self.stats.skipped += 1
                return False
            self._job = (tag, job)
            self._lock.notify()
            return True

    def collect(self) -> list[Outcome]:
        """The outcomes finished since the last call."""
        with self._lock:
            out, self._outcomes = self._outcomes, []
        return out

    def close(self, timeout: float = 5.0) -> None:
        """Stop the worker after its current job (waits at most timeout [s])."""
        with self._lock:
            self._closed = True
            self._job = None
            self._lock.notify()
        self._thread.join(timeout)

    def _work(self) -> None:
        while True:
            with self._lock:
                while self._job is None and not self._closed:
                    self._lock.wait()
                if self._closed:
                    return
                tag, job = self._job
                self._job = None
                self._running = True
            cpu0 = time.thread_time()
            outcome = _run(tag, job, self.stats)
            cpu = time.thread_time() - cpu0
            with self._lock:
                self._running = False
                self.stats.last_cpu_s = cpu
                self.stats.cpu_s += cpu
                self._rest_until = time.monotonic() + cpu * (1.0 / self.budget - 1.0)
                self._outcomes.append(outcome)


def _run(tag: Any, job: Callable[[], Any], stats: EstimatorStats) -> Outcome:
    try:
        value = job()
    except (ArithmeticError, ValueError, RuntimeError) as exc:    # never fatal
        stats.failed += 1
        return Outcome(tag, error=exc)
    stats.done += 1
    return Outcome(tag, value=value)
