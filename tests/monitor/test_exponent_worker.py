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


def test_a_budget_of_exactly_one_is_a_whole_core_and_the_message_names_the_budget():
    worker = ThreadedEstimator(1.0)
    assert worker.budget == 1.0
    worker.close()
    with pytest.raises(ValueError, match=r'^budget = 1.5 \(share of a core\) must lie in '
                                         r'\(0, 1\]$'):
        ThreadedEstimator(1.5)


def test_a_whole_core_budget_accepts_the_next_job_at_once():
    worker = ThreadedEstimator(budget=1.0)            # rest = c (1 / 1 - 1) = 0
    for tag in range(3):
        assert worker.submit(tag, lambda tag=tag: tag)
        _wait(lambda: not worker.busy)
    assert worker.stats.done == 3 and worker.stats.skipped == 0
    assert [o.tag for o in worker.collect()] == [0, 1, 2]
    worker.close()


def test_the_inline_estimator_counts_cpu_and_outcomes_in_order():
    inline = InlineEstimator()
    assert not inline.busy
    assert inline.stats.done == 0 and inline.stats.cpu_s == 0.0
    assert inline.submit('a', lambda: 1) and inline.submit('b', lambda: 2)

    def spin():
        t0 = time.thread_time()
        while time.thread_time() - t0 < 0.01:
            pass
    inline.submit('c', spin)
    assert inline.stats.last_cpu_s >= 0.01 and inline.stats.cpu_s >= inline.stats.last_cpu_s
    assert [(o.tag, o.value, o.error) for o in inline.collect()] == \
        [('a', 1, None), ('b', 2, None), ('c', None, None)]
    assert inline.collect() == [] and inline.stats.done == 3 and inline.stats.failed == 0
    inline.close()


@pytest.mark.parametrize('error', [ZeroDivisionError, ValueError, RuntimeError])
def test_arithmetic_value_and_runtime_errors_are_outcomes_others_propagate(error):
    inline = InlineEstimator()

    def fail():
        raise error('x')
    inline.submit('t', fail)
    (outcome,) = inline.collect()
    assert type(outcome.error) is error and inline.stats.failed == 1
    with pytest.raises(KeyError):
        inline.submit('k', lambda: {}['missing'])


def test_a_closed_worker_refuses_jobs_and_stops():
    worker = ThreadedEstimator(budget=0.5)
    worker.close()
    assert not worker._thread.is_alive()
    assert not worker.submit('late', lambda: 1)
    assert worker.stats.skipped == 1 and not worker.busy


class FakeClock:
    """Stands in for the module's `time`: wall (monotonic) and CPU (thread_time) set by hand."""

    def __init__(self, wall=0.5, cpu=4.0):
        self.wall, self.cpu = wall, cpu

    def monotonic(self):
        return self.wall

    def thread_time(self):
        return self.cpu


def test_the_rest_after_a_job_is_its_cpu_time_times_one_over_budget_minus_one(monkeypatch):
    from valve_twin.monitor import exponent_worker as ew
    clock = FakeClock()
    monkeypatch.setattr(ew, 'time', clock)
    worker = ThreadedEstimator(budget=0.25)
    assert worker._thread.name == 'exponent-worker' and worker._thread.daemon

    def job():                                   # 0.5 CPU seconds (binary-exact figures)
        clock.cpu += 0.5
        return 'done'
    assert worker.submit(1, job)                 # a fresh worker takes a job at once
    _wait(lambda: worker.collect() != [] or False)
    assert worker.stats.last_cpu_s == 0.5 and worker.stats.cpu_s == 0.5
    # rest = 0.5 (1 / 0.25 - 1) = 1.5 s of wall time after the job ended at wall 0.5
    clock.wall = 2.0 - 1e-9
    assert not worker.submit(2, job) and worker.stats.skipped == 1
    clock.wall = 2.0                             # the rest is over at 2.0 exactly
    assert worker.submit(3, job)
    _wait(lambda: not worker.busy)
    assert worker.stats.cpu_s == 1.0 and worker.stats.done == 2
    worker.close()


def test_the_inline_estimator_accumulates_the_cpu_of_its_jobs(monkeypatch):
    from valve_twin.monitor import exponent_worker as ew
    clock = FakeClock()
    monkeypatch.setattr(ew, 'time', clock)
    inline = InlineEstimator()

    def job(c):
        def run():
            clock.cpu += c
        return run
    inline.submit('a', job(0.25))
    inline.submit('b', job(0.5))
    assert inline.stats.last_cpu_s == pytest.approx(0.5)
    assert inline.stats.cpu_s == pytest.approx(0.75)
