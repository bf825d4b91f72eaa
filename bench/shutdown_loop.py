"""Ctrl-C at a random moment, N times: `valve-twin up --duration 2`, SIGINT to its process
group (what a terminal sends) at a random moment after the start, as a user would.

Each run starts `up --duration 2 --json` in a process group of its own and sends SIGINT
to the group after a uniformly random delay in [0, --max-delay] s from the start: during
imports, while compiling or loading numba's cache, while the nodes start, while the graph
runs, or after the duration (while it stops). Counts the exit codes of `up` and of its
children (from its --json summary), segfaults (-11, anywhere), the clean-up watchdog's
ends (-SIGALRM), and stack traces on stderr (Python tracebacks, `Fatal Python error`,
rclpy's `[FATAL]`, faulthandler dumps). Run from the repository root:

    .venv/bin/python bench/shutdown_loop.py [--runs 100] [--json bench/results/shutdown_loop.json]
"""

from __future__ import annotations

import argparse
import collections
import json
import os
from pathlib import Path
import random
import signal
import subprocess
import sys
import time

REPO = Path(__file__).resolve().parents[1]
STACK_MARKERS = ('Traceback (most recent call last)', 'Fatal Python error', '[FATAL]',
                 'Current thread 0x', 'Thread 0x', 'Segmentation fault')


def one_run(delay: float, domain: int, timeout: float) -> dict:
    t0 = time.monotonic()
    proc = subprocess.Popen(
        [sys.executable, '-m', 'valve_twin.cli', 'up', '--duration', '2', '--json',
         '--domain-id', str(domain)], cwd=REPO, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        proc.wait(timeout=delay)
        signalled = False                  # it ended by itself before the signal
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGINT)
        signalled = True
    try:
        out, err = proc.communicate(timeout=timeout)
        hung = False
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        hung = True
    try:
        summary = json.loads(out)
    except json.JSONDecodeError:
        summary = {}
    children = summary.get('exit_codes', {})
    stacks = [m for m in STACK_MARKERS if m in err]
    return {'delay_s': round(delay, 3), 'signalled': signalled, 'hung': hung,
            'wall_s': round(time.monotonic() - t0, 2), 'returncode': proc.returncode,
            'stopped_by': summary.get('stopped_by'), 'children': children,
            'cleanup_timeouts': summary.get('cleanup_timeouts', []),
            'stacks': stacks, 'stderr_tail': err[-1500:] if stacks or proc.returncode else ''}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--runs', type=int, default=100)
    parser.add_argument('--max-delay', type=float, default=12.0,
                        help='latest SIGINT after the start [s] (start-up + 2 s + stop)')
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--domain-id', type=int, default=70)
    parser.add_argument('--json', metavar='OUT')
    args = parser.parse_args()
    if args.runs < 1 or not args.max_delay > 0:
        parser.error('--runs must be >= 1 and --max-delay > 0')
    # what a terminal's shell gives its foreground job: SIGINT not ignored (a shell without
    # job control starts background commands with SIGINT ignored, and that is inherited)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    rng = random.Random(args.seed)
    runs = []
    for i in range(args.runs):
        run = one_run(rng.uniform(0.0, args.max_delay), args.domain_id, timeout=120.0)
        runs.append(run)
        print(f'{i + 1}/{args.runs}: SIGINT at {run["delay_s"]:.2f} s '
              f'{"" if run["signalled"] else "(ended first) "}-> {run["returncode"]} '
              f'{run["children"]} {run["stopped_by"]}'
              + (f' STACK {run["stacks"]}' if run['stacks'] else ''), flush=True)
    codes = collections.Counter(r['returncode'] for r in runs)
    child_codes = collections.Counter(c for r in runs for c in r['children'].values())
    result = {
        'runs': len(runs), 'max_delay_s': args.max_delay, 'seed': args.seed,
        'up_exit_codes': {str(k): v for k, v in sorted(codes.items(), key=str)},
        'child_exit_codes': {str(k): v for k, v in sorted(child_codes.items(), key=str)},
        'segfaults': sum(r['returncode'] == -11 or -11 in r['children'].values()
                         for r in runs),
        'cleanup_timeouts': sum(bool(r['cleanup_timeouts']) for r in runs),
        'runs_with_stack': sum(bool(r['stacks']) for r in runs),
        'hung': sum(r['hung'] for r in runs),
        'clean': sum(r['returncode'] == 0 and not r['stacks'] and
                     all(c == 0 for c in r['children'].values()) for r in runs),
        'stopped_by': dict(collections.Counter(str(r['stopped_by']) for r in runs)),
        'details': runs,
    }
    text = json.dumps(result, indent=1)
    if args.json:
        Path(args.json).write_text(text + '\n')
    print(json.dumps({k: v for k, v in result.items() if k != 'details'}, indent=1))
    return 0 if result['clean'] == result['runs'] else 1


if __name__ == '__main__':
    sys.exit(main())
