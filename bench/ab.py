"""Compare two commits side by side: one bench script run in each, interleaved A/B/A/B.

Not a test. Both commits are checked out into git worktrees under a temporary folder;
the script runs from each worktree with that worktree first on PYTHONPATH (so it imports
that commit's valve_twin, not the installed one), alternately A, B, A, B ... on this
machine, each run writing its figures with the script's own `--json FILE`. Every
numeric figure found under the same key in both sides' JSON is reported as the median
over the repeats of A and of B and the ratio B/A, with the run's wall time.

    .venv/bin/python bench/ab.py A B SCRIPT [--repeats 3] [--warmup 0] [-- SCRIPT ARGS]

    e.g. bench/ab.py HEAD~1 HEAD bench/replay_timing.py --repeats 2 -- --seconds 2

Both sides are commits (commit work in progress first). A worktree has its own paths,
so numba compiles the integrators once in each (a minute or more per side with an empty
cache); `--warmup 1` runs each side once unreported.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def numbers(tree, prefix: str = '') -> dict[str, float]:
    """Every int/float leaf of a JSON tree, keyed by its path ('rows/T1_m0.0005_Q10/rtf';
    a list item is named by its `cell`, `case`, `name` or `label`, else its index)."""
    out: dict[str, float] = {}
    if isinstance(tree, dict):
        for key, value in tree.items():
            out.update(numbers(value, f'{prefix}{key}/'))
    elif isinstance(tree, list):
        for i, value in enumerate(tree):
            name = next((value[k] for k in ('cell', 'case', 'name', 'label')
                         if isinstance(value, dict) and isinstance(value.get(k), str)), i)
            out.update(numbers(value, f'{prefix}{name}/'))
    elif isinstance(tree, (int, float)) and not isinstance(tree, bool):
        out[prefix.rstrip('/')] = float(tree)
    return out


def run_once(tree: Path, script: str, args: list[str], out: Path) -> dict[str, float]:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(tree)] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]))
    out.unlink(missing_ok=True)          # never read the previous run's figures
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, script, *args, '--json', str(out)], cwd=tree,
                          env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                          text=True)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise SystemExit(f'ab: {script} failed in {tree.name} (exit {proc.returncode}):\n'
                         f'{proc.stderr[-2000:]}')
    figures = numbers(json.loads(out.read_text()))
    figures['wall_s'] = wall
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('a', help='commit A (the baseline)')
    parser.add_argument('b', help='commit B')
    parser.add_argument('script', help='bench script, relative to the repository root')
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--warmup', type=int, default=0, help='unreported runs per side')
    argv = sys.argv[1:]
    split = argv.index('--') if '--' in argv else len(argv)
    args, script_args = parser.parse_args(argv[:split]), argv[split + 1:]
    commits = {}
    for label, rev in (('A', args.a), ('B', args.b)):
        commits[label] = subprocess.run(['git', 'rev-parse', '--verify', f'{rev}^{{commit}}'],
                                        cwd=REPO, capture_output=True, text=True,
                                        check=True).stdout.strip()
    with tempfile.TemporaryDirectory(prefix='valve_twin_ab_') as tmp:
        trees = {label: Path(tmp) / label for label in commits}
        try:
            for label, sha in commits.items():
                subprocess.run(['git', 'worktree', 'add', '--detach', '--quiet',
                                str(trees[label]), sha], cwd=REPO, check=True)
            results: dict[str, list[dict[str, float]]] = {'A': [], 'B': []}
            for i in range(args.warmup + args.repeats):
                for label in ('A', 'B'):
                    figures = run_once(trees[label], args.script, script_args,
                                       Path(tmp) / f'{label}.json')
                    if i >= args.warmup:
                        results[label].append(figures)
                    print(f'run {i + 1} {label}: {figures["wall_s"]:.1f} s'
                          + (' (warm-up)' if i < args.warmup else ''), file=sys.stderr)
        finally:
            for tree in trees.values():
                subprocess.run(['git', 'worktree', 'remove', '--force', str(tree)],
                               cwd=REPO, stderr=subprocess.DEVNULL)
            subprocess.run(['git', 'worktree', 'prune'], cwd=REPO)
    print(f'A = {args.a} ({commits["A"][:10]}), B = {args.b} ({commits["B"][:10]}), '
          f'{args.script} {" ".join(script_args)}; median of {args.repeats}, interleaved')
    keys = [k for k in results['A'][0] if all(k in r for r in results['A'] + results['B'])]
    width = max(len(k) for k in keys)
    print(f'{"figure":<{width}}  {"A":>12}  {"B":>12}  {"B/A":>8}')
    for key in keys:
        a = statistics.median(r[key] for r in results['A'])
        b = statistics.median(r[key] for r in results['B'])
        ratio = f'{b / a:8.3f}' if a else '       -'
        print(f'{key:<{width}}  {a:12.6g}  {b:12.6g}  {ratio}')


if __name__ == '__main__':
    main()
