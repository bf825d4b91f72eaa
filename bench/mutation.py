"""Mutation testing of the pure-Python modules with mutmut (scope: setup.cfg [mutmut]).

    .venv/bin/python bench/mutation.py run [--skip GLOB] [--only GLOB] [--redo | --redo-only]
    .venv/bin/python bench/mutation.py report [--survivors]

`run` runs `mutmut run` with numba's cache in one fixed folder (NUMBA_CACHE_DIR, default
$XDG_CACHE_HOME/valve_twin/numba-mutation): without it valve_twin._numba_cache keys the
cache by a hash of core/, integrate/ and chaos/, and every mutant of a file there would
recompile all kernels (minutes). The kernels themselves are never mutated, so the fixed
cache stays valid; the first run compiles them once for the copy under mutants/.
mutmut forks one worker per mutant from a process that has imported everything and runs
only the tests that call the mutated function. Results stay in mutants/ (ignored by git);
a second `run` only tries the mutants not yet decided (or those whose function changed);
`--redo` retries the survivors, the untested and the timed out too (after new tests),
`--redo-only` those alone; `--skip`/`--only` pick mutants by name glob. tests/ is copied
afresh into mutants/ at each run.

`report` prints, per module, the killed / survived / timeout / no-test counts and the
score killed / (killed + survived + timeout + no tests + suspicious); with --survivors it
lists every surviving mutant as file:line and the changed line.
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import os
import re
import shutil
import subprocess
import sys
from collections import Counter
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
MUTMUT = Path(sys.executable).with_name('mutmut')

STATUS = {1: 'killed', 3: 'killed', 0: 'survived', 5: 'no tests', 33: 'no tests',
          34: 'skipped', 36: 'timeout', 24: 'timeout', -24: 'timeout', 152: 'timeout',
          255: 'timeout', None: 'not checked', 37: 'type check'}
COLUMNS = ('killed', 'survived', 'timeout', 'no tests', 'suspicious', 'not checked')


def numba_cache() -> str:
    base = Path(os.environ.get('XDG_CACHE_HOME') or Path.home() / '.cache')
    return str(base / 'valve_twin' / 'numba-mutation')


def select(only: list[str], skip: list[str], redo: bool, new: bool = True) -> list[str]:
    """Mutants not yet decided (with redo: also the survivors, the untested and the timed
    out; with new False only those) whose names match a glob of `only` (all when empty)
    and none of `skip`."""
    undecided = ({'not checked'} if new else set()) | (
        {'survived', 'no tests', 'timeout', 'suspicious'} if redo else set())
    return [name for codes in results().values() for name, code in codes.items()
            if status(code) in undecided
            and (not only or any(fnmatch.fnmatch(name, g) for g in only))
            and not any(fnmatch.fnmatch(name, g) for g in skip)]


def run(max_children: int, names: list[str]) -> int:
    if not MUTMUT.exists():
        print(f'{MUTMUT} not found: .venv/bin/python -m pip install mutmut==3.8.1',
              file=sys.stderr)
        return 2
    (REPO / 'mutants').mkdir(exist_ok=True)
    # mutmut copies tests/ only when mutants/tests is missing: drop it so the run sees
    # the tests as they are now
    shutil.rmtree(REPO / 'mutants' / 'tests', ignore_errors=True)
    env = dict(os.environ)
    env.setdefault('NUMBA_CACHE_DIR', numba_cache())
    cmd = [str(MUTMUT), 'run', '--max-children', str(max_children), *names]
    return subprocess.call(cmd, cwd=REPO, env=env)


def results() -> dict[str, dict[str, int | None]]:
    """exit code by mutant name, per source file (relative path)."""
    out = {}
    for meta in sorted((REPO / 'mutants').rglob('*.py.meta')):
        src = meta.relative_to(REPO / 'mutants').as_posix().removesuffix('.meta')
        out[src] = json.loads(meta.read_text())['exit_code_by_key']
    return out


def status(code: int | None) -> str:
    return STATUS.get(code, 'suspicious')


def score(counts: Counter) -> float:
    decided = sum(counts[c] for c in COLUMNS if c != 'not checked')
    return 100.0 * counts['killed'] / decided if decided else float('nan')


def _diff(name: str, src: str) -> tuple[str, str]:
    """(removed line, added line) of a mutant, from mutmut's own diff."""
    from mutmut.mutation.diff_apply import get_diff_for_mutant
    cwd = os.getcwd()
    os.chdir(REPO)
    try:
        diff = get_diff_for_mutant(name, path=src)
    finally:
        os.chdir(cwd)
    minus = [ln[1:].strip() for ln in diff.splitlines()
             if ln.startswith('-') and not ln.startswith('---')]
    plus = [ln[1:].strip() for ln in diff.splitlines()
            if ln.startswith('+') and not ln.startswith('+++')]
    return ' / '.join(minus), ' / '.join(plus)


def _line_of(src: str, name: str, removed: str) -> int:
    """Line number of the removed text in the source, searched from its function on."""
    lines = (REPO / src).read_text().splitlines()
    func = re.sub(r'__mutmut_\d+$', '', name.rpartition('.')[-1]).split('ǁ')[-1]
    start = next((i for i, ln in enumerate(lines)
                  if re.match(rf'\s*(async\s+)?def {re.escape(func)}\b', ln)), 0)
    first = removed.split(' / ')[0]
    for i in range(start, len(lines)):
        if first and lines[i].strip() == first:
            return i + 1
    return start + 1


def report(survivors: bool) -> None:
    total = Counter()
    print('| module | mutants | killed | survived | timeout | no tests | suspicious | '
          'not checked | score |')
    print('|---|---:|---:|---:|---:|---:|---:|---:|---:|')
    for src, codes in results().items():
        counts = Counter(status(c) for c in codes.values())
        total += counts
        cells = ' | '.join(str(counts[c]) for c in COLUMNS)
        print(f'| {src} | {len(codes)} | {cells} | {score(counts):.1f} % |')
    cells = ' | '.join(str(total[c]) for c in COLUMNS)
    print(f'| **all** | {sum(total.values())} | {cells} | **{score(total):.1f} %** |')
    if not survivors:
        return
    print()
    for src, codes in results().items():
        left = [n for n, c in codes.items() if status(c) in ('survived', 'no tests',
                                                              'suspicious', 'timeout')]
        if not left:
            continue
        print(f'\n### {src}\n')
        for name in sorted(left, key=lambda n: (n.rpartition('__mutmut_')[0],
                                                int(n.rpartition('_')[-1]))):
            removed, added = _diff(name, src)
            line = _line_of(src, name, removed)
            short = name.rpartition('.')[-1].replace('ǁ', '.').removeprefix('x.')
            print(f'- {src}:{line} `{short}` ({status(codes[name])}): '
                  f'`{removed[:110]}` -> `{added[:110]}`')


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest='cmd', required=True)
    r = sub.add_parser('run', help='mutmut run with a fixed numba cache')
    r.add_argument('--max-children', type=int, default=1)
    r.add_argument('names', nargs='*', help='mutants to (re)run (globs as mutmut takes)')
    r.add_argument('--only', action='append', default=[], metavar='GLOB',
                   help='run the undecided mutants whose names match (repeatable)')
    r.add_argument('--skip', action='append', default=[], metavar='GLOB',
                   help='leave out the undecided mutants whose names match (repeatable)')
    r.add_argument('--redo', action='store_true',
                   help='rerun the survivors, the untested and the timed out too')
    r.add_argument('--redo-only', action='store_true',
                   help='rerun the survivors, the untested and the timed out, no others')
    p = sub.add_parser('report', help='per-module counts and scores (markdown)')
    p.add_argument('--survivors', action='store_true', help='list the surviving mutants')
    args = ap.parse_args()
    if args.cmd == 'run':
        names = args.names
        if args.only or args.skip or args.redo or args.redo_only:
            names = names + select(args.only, args.skip, args.redo or args.redo_only,
                                   new=not args.redo_only)
            if not names:
                print('no mutants to run')
                return 0
        return run(args.max_children, names)
    report(args.survivors)
    return 0


if __name__ == '__main__':
    sys.exit(main())
