"""Benchmark of the sweep engine: the paper's 32 table cells on dask, 1 and 2 workers.

Not a test: one run on this machine, side by side. Each configuration computes the 32
cells of Tab. 1 and Tab. 2 (0.2 s from rest each, rtol 1e-6) with an empty cache, after
the workers have loaded the JIT (warm): in-process without dask (the reference), a local
cluster of 1 and of 2 worker processes, and an external scheduler (`dask scheduler` and
two `dask worker` processes on 127.0.0.1) through --scheduler. Prints cases/s and the
scaling efficiency (t_1 / t_2) / 2; cluster start-up is reported apart.

    .venv/bin/python bench/sweep.py [--repeats 3] [--json bench/results/sweep.json]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from valve_twin.studies.case_metrics import run_case
from valve_twin.studies.cases import stability_table_cells
from valve_twin.studies.sweep_engine import run_sweep
from valve_twin.studies.sweep_spec import Case

VENV_BIN = Path(sys.executable).parent


def table_cases() -> list[Case]:
    return [Case(c.overrides, c.q_lpm, 0.2, 1e-6) for c in stability_table_cells()]


def serial(cases: list[Case]) -> float:
    from valve_twin.integrate.session import warm_up
    warm_up()
    t0 = time.perf_counter()
    for c in cases:
        run_case(c.overrides, c.q_lpm, duration=c.duration, rtol=c.rtol)
    return time.perf_counter() - t0


def on_dask(cases: list[Case], **kwargs) -> tuple[float, float, int]:
    with tempfile.TemporaryDirectory() as tmp:
        result = run_sweep(cases, Path(tmp) / 'cache', progress=False, **kwargs)
    assert result.failed == 0 and result.computed == len(cases)
    return result.wall_s, result.startup_s, result.workers


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def external(cases: list[Case], repeats: int) -> tuple[list[float], float]:
    port = _free_port()
    address = f'tcp://127.0.0.1:{port}'
    dask = str(VENV_BIN / 'dask')
    quiet = {'stdout': subprocess.DEVNULL, 'stderr': subprocess.DEVNULL,
             'start_new_session': True}
    procs = [subprocess.Popen([dask, 'scheduler', '--host', '127.0.0.1', '--port', str(port),
                               '--no-dashboard'], **quiet)]
    try:
        procs += [subprocess.Popen([dask, 'worker', address, '--nthreads', '1', '--nworkers',
                                    '1', '--host', '127.0.0.1', '--no-dashboard'], **quiet)
                  for _ in range(2)]
        from dask.distributed import Client
        with Client(address, timeout='60s') as client:
            client.wait_for_workers(2, timeout=120)
        runs = [on_dask(cases, scheduler=address) for _ in range(repeats)]
        return [r[0] for r in runs], runs[0][1]
    finally:
        for proc in reversed(procs):
            try:
                os.killpg(proc.pid, signal.SIGTERM)
                proc.wait(timeout=20)
            except (ProcessLookupError, subprocess.TimeoutExpired):
                pass


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--json', metavar='FILE')
    args = parser.parse_args()
    cases = table_cases()
    n = len(cases)
    rows = {'in-process, no dask': ([serial(cases) for _ in range(args.repeats)], 0.0, 1)}
    for workers in (1, 2):
        runs = [on_dask(cases, workers=workers) for _ in range(args.repeats)]
        rows[f'local cluster, {workers} worker(s)'] = ([r[0] for r in runs], runs[0][1],
                                                       runs[0][2])
    walls, startup = external(cases, args.repeats)
    rows['external scheduler, 2 workers'] = (walls, startup, 2)
    print(f'{n} table cells, 0.2 s each, rtol 1e-6, warm JIT, empty cache '
          f'(median of {args.repeats}):')
    results = {}
    for name, (walls, startup, workers) in rows.items():
        wall = statistics.median(walls)
        results[name] = {'wall_s': wall, 'cases_per_s': n / wall, 'startup_s': startup,
                         'workers': workers, 'walls': walls}
        print(f'  {name:32s} {wall:6.2f} s  {n / wall:6.1f} cases/s  (start-up '
              f'{startup:4.1f} s)')
    t1 = results['local cluster, 1 worker(s)']['wall_s']
    t2 = results['local cluster, 2 worker(s)']['wall_s']
    efficiency = t1 / t2 / 2
    print(f'scaling efficiency 1 -> 2 local workers: {efficiency:.0%} (target >= 80 %)')
    print(f'32 cells on 2 workers: {t2:.2f} s wall (target < 10 s)')
    if args.json:
        Path(args.json).write_text(json.dumps({'results': results, 'efficiency': efficiency},
                                              indent=1) + '\n')


if __name__ == '__main__':
    main()
