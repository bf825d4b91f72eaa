"""Benchmark of a large sweep: a mass x flow class map on 1 and 2 local workers.

Not a test: one run on this machine. The map is `--masses` masses from 0.5 to 30.5 g
(linear) by `--flows` flows from 1 to 500 L/min (geometric), 0.2 s from rest each, as
`valve-twin sweep --grid mass=0.0005:0.0305:N --q log:1:500:M` runs it: with an empty
cache, after the workers have loaded the JIT, with and without the equilibrium figures
(`--no-equilibria`). Reported per configuration: cases/s, the wall time, the projection to
100 000 cases, and the scaling efficiency (t_1 / t_2) / 2 from 1 to 2 workers.

    .venv/bin/python bench/sweep_map.py [--masses 100] [--flows 100] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from valve_twin.studies.sweep_engine import run_sweep
from valve_twin.studies.sweep_spec import spec_from_mapping

RESULTS = Path(__file__).resolve().parent / 'results'


def run(masses: int, flows: int, workers: int, equilibria: bool) -> dict:
    spec = spec_from_mapping({'grid': {'mass': f'0.0005:0.0305:{masses}'},
                              'flows_lpm': f'log:1:500:{flows}', 'equilibria': equilibria})
    cases = spec.cases()
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        result = run_sweep(cases, Path(tmp) / 'cache', workers=workers, progress=True)
        total = time.perf_counter() - t0
    rate = result.computed / result.wall_s
    return {'cases': len(cases), 'workers': workers, 'equilibria': equilibria,
            'wall_s': result.wall_s, 'startup_s': result.startup_s, 'total_s': total,
            'cases_per_s': rate, 'projected_100k_s': 100_000 / rate,
            'failed': result.failed,
            'classes': {c: sum(r.get('class') == c for r in result.rows)
                        for c in ('stable', 'transient_chatter', 'unstable')}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--masses', type=int, default=100)
    parser.add_argument('--flows', type=int, default=100)
    parser.add_argument('--json', type=Path, default=RESULTS / 'sweep_map.json')
    args = parser.parse_args()
    rows = [run(args.masses, args.flows, w, eq) for eq in (True, False) for w in (1, 2)]
    for r in rows:
        print(f"{r['cases']} cases, {r['workers']} worker(s), equilibria "
              f"{'on ' if r['equilibria'] else 'off'}: {r['wall_s']:7.1f} s "
              f"({r['cases_per_s']:6.1f} cases/s, +{r['startup_s']:.1f} s start), "
              f"100 000 cases in {r['projected_100k_s'] / 60:5.1f} min; {r['classes']}")
    by = {(r['workers'], r['equilibria']): r for r in rows}
    scaling = {eq: by[(1, eq)]['wall_s'] / by[(2, eq)]['wall_s'] / 2 for eq in (True, False)}
    print(f'scaling 1 -> 2 workers: {scaling[True]:.0%} with equilibria, '
          f'{scaling[False]:.0%} without')
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({'rows': rows, 'scaling': {str(k): v for k, v in
                                                               scaling.items()}}, indent=1))


if __name__ == '__main__':
    main()
