"""Benchmark of a first run on an empty numba cache: `valve-twin up` compiles, then runs.

Not a test (minutes of compiling). What a fresh install or an update of the compiled
sources meets: `up --duration 2` with NUMBA_CACHE_DIR pointed at an empty folder. Reported:
whether the run passed (exit 0, the graph ran, every node exited 0), the compile's wall
time per part as `up` reports it, and the whole run's wall time; then the same run again,
now loading from the cache.

    .venv/bin/python bench/cold_start.py [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def run_up(cache: Path) -> dict:
    env = {**os.environ, 'NUMBA_CACHE_DIR': str(cache),
           'ROS_DOMAIN_ID': str(150 + os.getpid() % 50)}
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, '-m', 'valve_twin.cli', 'up', '--duration', '2',
                           '--json'], cwd=REPO, env=env, capture_output=True, text=True,
                          timeout=3600)
    wall = time.monotonic() - t0
    try:
        summary = json.loads(proc.stdout)
    except ValueError:
        summary = {}
    return {'exit_status': proc.returncode, 'wall_s': wall,
            'passed': proc.returncode == 0 and summary.get('stopped_by') == 'duration'
            and summary.get('samples_received', 0) > 0,
            'compile_s': summary.get('compile_s'), 'exit_codes': summary.get('exit_codes'),
            'progress_lines': [ln for ln in proc.stderr.splitlines() if 'compil' in ln]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--json', type=Path)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        cold = run_up(Path(tmp) / 'numba')
        warm = run_up(Path(tmp) / 'numba')
    for name, row in (('cold cache', cold), ('warm cache', warm)):
        print(f'{name}: passed {row["passed"]} (exit {row["exit_status"]}), compile '
              f'{row["compile_s"]}, whole run {row["wall_s"]:.1f} s; nodes {row["exit_codes"]}')
    if args.json:
        args.json.write_text(json.dumps({'cold': cold, 'warm': warm}, indent=2))


if __name__ == '__main__':
    main()
