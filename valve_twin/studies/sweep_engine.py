"""Running a sweep on dask.distributed, with a result cache per case (resumable).

Pure module (no ROS). Cases run as tasks on a local cluster (one single-threaded worker
process per core, every port bound to 127.0.0.1, the scheduler's HTTP routes on a free
port) or on an existing scheduler (`tcp://HOST:PORT`, whose workers must have valve_twin
installed). Each finished case is
written at once to `cache_dir/<key>.json` (the key: sweep_spec.Case.key), so a sweep that
is interrupted resumes where it stopped, and a second sweep over overlapping cases
computes only the new ones. A case that raises is recorded with its error; the sweep goes
on. Deterministic errors (a bad parameter, a failed integration, a math error) are cached,
since the same code would fail again; others (memory, I/O, a dead worker) are not, so the
next run retries them. A row computed by a worker whose code version differs from the
client's is reported (`code_mismatch`) and not cached.

A local cluster ends quietly: its workers drop the one record dask logs as an error
when a worker closes with a heartbeat still awaiting the scheduler's reply (a
CommClosedError traceback each; workers heartbeat every 0.5 s, so the slower the
scheduler replies, the likelier); every other record, and a heartbeat that fails while
the worker runs, still shows.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import logging
import os
import time
from pathlib import Path
from typing import Any

from valve_twin.errors import ParameterError
from valve_twin.studies.sweep_spec import Case, code_version

BATCHES_PER_WORKER = 8        #: tasks per worker at least
MAX_BATCH = 64                #: cases per task at most (1-4 s of a core at 20-60 ms a case)
CONNECT_TIMEOUT_S = 30.0
"""How long a connection to an existing scheduler may take before it counts as
unreachable."""


@dataclasses.dataclass(frozen=True)
class SweepResult:
    """rows: one per case, in case order; counts of computed, cached and failed cases."""

    rows: list[dict[str, Any]]
    wall_s: float
    workers: int
    computed: int
    cached: int
    failed: int
    startup_s: float


@functools.lru_cache(maxsize=1)
def _worker_code() -> str:
    return code_version()


def evaluate(case: dict[str, Any]) -> dict[str, Any]:
    """One case on a worker: its figures, or its error (never raises). `code` is the
    worker's code version; `transient` marks an error that another run may not repeat."""
    from valve_twin.errors import IntegrationError, ParameterError
    from valve_twin.studies.case_metrics import run_case
    try:
        row = {'status': 'ok', **run_case(case['overrides'], case['q_lpm'],
                                          duration=case['duration'], rtol=case['rtol'],
                                          trace_hz=case.get('trace_hz', 0.0),
                                          indicators=case.get('indicators', False),
                                          equilibria=case.get('equilibria', True))}
    except Exception as exc:                        # recorded; the sweep goes on
        deterministic = isinstance(exc, (ParameterError, IntegrationError, ValueError,
                                         ArithmeticError))
        row = {'status': 'error', 'error': f'{type(exc).__name__}: {exc}',
               'overrides': case['overrides'], 'q_lpm': case['q_lpm'],
               'transient': not deterministic}
    row['code'] = _worker_code()
    return row


def evaluate_batch(cases: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """`evaluate` on each case of a batch, on one worker (one task: the scheduler's and
    the transfer's cost per task, about 30 ms, is paid once a batch)."""
    return [evaluate(case) for case in cases]


def batch_size(pending: int, workers: int) -> int:
    """Cases per task: BATCHES_PER_WORKER tasks per worker at least (the load stays
    balanced to the end), at most MAX_BATCH cases (a resumed sweep loses at most one
    batch per worker)."""
    return max(1, min(MAX_BATCH, pending // max(1, BATCHES_PER_WORKER * workers)))


def _warm_up() -> float:
    """Load (or compile) the JIT and import what a case needs, once per worker."""
    from valve_twin.studies.case_metrics import run_case
    t0 = time.perf_counter()
    run_case({}, 10.0, duration=1e-3)
    return time.perf_counter() - t0


def _write_atomic(path: Path, row: dict[str, Any]) -> None:
    tmp = path.with_suffix(f'.tmp{os.getpid()}')
    tmp.write_text(json.dumps(row, sort_keys=True))
    os.replace(tmp, path)


def _read_cached(path: Path) -> dict[str, Any] | None:
    """A cached row, or None (absent, cut short by a crash, or not a row: recompute)."""
    try:
        row = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return row if isinstance(row, dict) and row.get('status') in ('ok', 'error') else None


def dask_setup(worker) -> None:
    """Preload hook of the local cluster's workers (each worker process imports this module
    and calls it once at start): their own heartbeat failure while they close is dropped
    (the heartbeat's connection, closed by the worker itself, raises an OSError that dask
    logs with a traceback)."""
    from distributed.core import Status

    def keep(record: logging.LogRecord) -> bool:
        exc = record.exc_info[1] if record.exc_info else None
        return not (record.funcName == 'heartbeat' and isinstance(exc, OSError)
                    and worker.status in (Status.closing, Status.closed))
    logging.getLogger('distributed.worker').addFilter(keep)


def open_client(scheduler: str | None, workers: int | None):
    """(client, cluster or None): a local cluster on 127.0.0.1, or the given scheduler."""
    import dask
    from dask.distributed import Client, LocalCluster
    if scheduler:
        try:
            return Client(scheduler, timeout=f'{CONNECT_TIMEOUT_S:g}s'), None
        except (OSError, TimeoutError) as exc:      # unreachable: dask's own OSError
            raise ParameterError(f'scheduler {scheduler}: cannot connect within '
                                 f'{CONNECT_TIMEOUT_S:g} s ({type(exc).__name__}); is it '
                                 'running and reachable from here?') from None
    cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                           processes=True, host='127.0.0.1', dashboard_address='127.0.0.1:0',
                           silence_logs=logging.ERROR,
                           preload=[*dask.config.get('distributed.worker.preload'), __name__])
    return Client(cluster), cluster


def run_sweep(cases: list[Case], cache_dir: str | Path, *, scheduler: str | None = None,
              workers: int | None = None, progress: bool = True) -> SweepResult:
    """Compute every case not in the cache, on dask; rows in case order."""
    cache = Path(cache_dir)
    for stale in cache.glob('*.tmp*'):              # left by a crash between write and rename
        stale.unlink(missing_ok=True)
    code = code_version()
    keys = [c.key(code) for c in cases]
    rows: list[dict[str, Any] | None] = [_read_cached(cache / f'{k}.json') for k in keys]
    pending = [i for i, row in enumerate(rows) if row is None]
    for row in rows:
        if row is not None:
            row['cached'] = True
    n_workers = 0
    computed = 0
    startup = 0.0
    t0 = time.perf_counter()
    if pending:
        from dask.distributed import as_completed
        from tqdm import tqdm
        client, cluster = open_client(scheduler, workers)
        cache.mkdir(parents=True, exist_ok=True)      # once a scheduler is reached
        try:
            client.run(_warm_up)
            n_workers = len(client.scheduler_info()['workers'])
            startup = time.perf_counter() - t0
            t0 = time.perf_counter()
            size = batch_size(len(pending), n_workers)
            batches = [pending[j:j + size] for j in range(0, len(pending), size)]
            futures = {client.submit(evaluate_batch,
                                     [dataclasses.asdict(cases[i]) for i in batch],
                                     pure=False, key=f'cases-{keys[batch[0]]}-{len(batch)}'):
                       batch for batch in batches}
            bar = tqdm(total=len(pending), desc='sweep', unit='case', disable=not progress)
            for future in as_completed(futures):
                batch = futures[future]
                try:
                    results = future.result()
                except Exception as exc:            # a worker died: not cached, recorded
                    results = [{'status': 'error', 'error': f'{type(exc).__name__}: {exc}',
                                'overrides': cases[i].overrides, 'q_lpm': cases[i].q_lpm,
                                'lost': True} for i in batch]
                for i, row in zip(batch, results, strict=True):
                    if not row.pop('lost', False):
                        row['key'] = keys[i]
                        if row.get('code') != code:     # a worker runs other code
                            row['code_mismatch'] = True
                        elif not row.get('transient'):
                            _write_atomic(cache / f'{keys[i]}.json', row)
                    row['cached'] = False
                    rows[i] = row
                    computed += 1
                bar.update(len(batch))
            bar.close()
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    done = [r for r in rows if r is not None]
    return SweepResult(rows=done, wall_s=time.perf_counter() - t0, workers=n_workers,
                       computed=computed, cached=len(done) - computed,
                       failed=sum(r.get('status') != 'ok' for r in done), startup_s=startup)


def science(row: dict[str, Any]) -> dict[str, Any]:
    """A row without what depends on the run (wall time, cache flag): for comparisons."""
    return {k: v for k, v in row.items() if k not in ('wall_s', 'cached', 'code')}
