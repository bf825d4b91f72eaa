"""A sweep on a local cluster ends without the cluster's own shutdown tracebacks.

The noise comes from a worker that closes while one of its heartbeats awaits the
scheduler's reply. The CLI test makes that happen every time, with a scheduler preload
(dask's `distributed.scheduler.preload`, set through the environment): the scheduler
holds every heartbeat reply, and closes the workers only once each has a heartbeat held.
"""

from __future__ import annotations

import logging
import os
from types import SimpleNamespace
import subprocess

from conftest import REPO, VENV_BIN
from valve_twin.studies.sweep_engine import dask_setup

HOLD_HEARTBEATS = """
import asyncio
from pathlib import Path

held = set()
all_held = asyncio.Event()


def dask_setup(scheduler):
    reply = scheduler.handlers['heartbeat_worker']
    retire = scheduler.handlers['retire_workers']

    async def heartbeat_worker(**kwargs):
        answer = reply(**kwargs)
        held.add(kwargs['address'])
        if held >= set(scheduler.workers):
            all_held.set()
        await asyncio.Event().wait()          # no reply until the worker closes
        return answer

    async def retire_workers(**kwargs):
        await all_held.wait()
        return await retire(**kwargs)

    scheduler.handlers['heartbeat_worker'] = heartbeat_worker
    scheduler.handlers['retire_workers'] = retire_workers


def dask_teardown(scheduler):
    Path(__file__).with_suffix('.held').write_text(str(len(held)))
"""


def test_a_sweep_ends_quietly_though_each_worker_closes_with_a_heartbeat_unanswered(tmp_path):
    preload = tmp_path / 'hold_heartbeats.py'
    preload.write_text(HOLD_HEARTBEATS)
    env = {**os.environ, 'DASK_DISTRIBUTED__SCHEDULER__PRELOAD': f'["{preload}"]'}
    proc = subprocess.run([str(VENV_BIN / 'valve-twin'), 'sweep', '--grid', 'mass=0.0005,0.001',
                           '--q', '10,50', '--duration', '0.002', '--workers', '2',
                           '--out', str(tmp_path / 'out')],
                          capture_output=True, text=True, timeout=120, cwd=REPO, env=env)
    assert proc.returncode == 0, proc.stderr
    assert preload.with_suffix('.held').read_text() == '2'     # both workers: one held
    assert '4 computed on 2 workers' in proc.stdout
    assert 'Traceback' not in proc.stderr and 'CommClosedError' not in proc.stderr, proc.stderr


def heartbeat(log: logging.Logger) -> None:
    """Logs as dask's Worker.heartbeat does when its connection closes (same name)."""
    try:
        raise ConnectionResetError('Stream is closed')
    except OSError:
        log.exception('Failed to communicate with scheduler during heartbeat.')


def test_only_the_heartbeat_failure_of_a_closing_worker_is_dropped(caplog):
    from distributed.core import Status
    log = logging.getLogger('distributed.worker')
    before = list(log.filters)
    worker = SimpleNamespace(status=Status.running)
    dask_setup(worker)
    try:
        with caplog.at_level(logging.ERROR, logger='distributed.worker'):
            heartbeat(log)                                  # running: a real failure, kept
            worker.status = Status.closing
            heartbeat(log)                                  # closing: its own noise, dropped
            log.error('another error while closing')        # kept
        assert [r.getMessage() for r in caplog.records] == [
            'Failed to communicate with scheduler during heartbeat.',
            'another error while closing']
    finally:
        for added in [f for f in log.filters if f not in before]:
            log.removeFilter(added)
