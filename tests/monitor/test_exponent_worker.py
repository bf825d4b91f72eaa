"""The estimators of the finite-time exponents: never blocking the caller, skips counted."""

from __future__ import annotations

import threading
import time

import pytest

from valve_twin.monitor.exponent_worker import InlineEstimator, ThreadedEstimator


def _wait(predicate, timeout=10.0):
    deadline = time.monotonic() + timeout       # a hang guard, not a timing assertion
    while not predicate():
        assert time.monotonic() < deadline
        time.sleep(0.001)


def test_a_job_offered_while_the_worker_is_busy_is_skipped_and_counted():
    release = threading.Event()
    started = threading.Event()
    worker = ThreadedEstimator(budget=1.0)

    def slow():
        started.set()
        release.wait(10.0)
        return 42
    assert worker.submit('a', slow)
    started.wait(10.0)
    assert worker.busy
    assert not worker.submit('b', lambda: 0)    # returns at once: the caller never waits
    assert not worker.submit('c', lambda: 0)
    assert worker.stats.skipped == 2
    release.set()
    _wait(lambda: not worker.busy)
    outcomes = worker.collect()
    assert [(o.tag, o.value) for o in outcomes] == [('a', 42)]
    assert worker.stats.done == 1 and worker.collect() == []
    worker.close()


def test_the_worker_rests_after_a_job_in_proportion_to_its_cpu():
    """budget 0.01: a job of c CPU seconds is followed by 99 c of rest."""
    worker = ThreadedEstimator(budget=0.01)

    def spin():
        t0 = time.thread_time()
        while time.thread_time() - t0 < 0.02:
            pass
    assert worker.submit(1, spin)
    _wait(lambda: worker.collect() or False)
    assert worker.stats.last_cpu_s >= 0.02
    assert not worker.submit(2, spin)            # resting for about 2 s
    assert worker.stats.skipped == 1
    worker.close()


@pytest.mark.parametrize('make', [InlineEstimator, lambda: ThreadedEstimator(budget=1.0)])
def test_errors_of_a_job_come_back_as_outcomes(make):
    estimator = make()

    def fail():
        raise FloatingPointError('collapsed')
    assert estimator.submit('x', fail)
    _wait(lambda: not estimator.busy)
    (outcome,) = estimator.collect()
    assert isinstance(outcome.error, FloatingPointError) and outcome.value is None
    assert estimator.stats.failed == 1
    estimator.close()


def test_the_inline_estimator_runs_at_once():
    inline = InlineEstimator()
    assert inline.submit('t', lambda: 7)
    assert [o.value for o in inline.collect()] == [7]


@pytest.mark.parametrize('budget', [0.0, -0.1, 1.5])
def test_a_budget_outside_zero_to_one_is_refused(budget):
    with pytest.raises(ValueError, match='budget'):
        ThreadedEstimator(budget)
