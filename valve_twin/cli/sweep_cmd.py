"""`valve-twin sweep`: a parameter grid over flows on dask, cached per case (resumable)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from valve_twin.cli import _checks
from valve_twin.cli._dask_tls import add_cluster_options, apply_tls
from valve_twin.cli._common import add_json_option, emit_json
from valve_twin.errors import ParameterError

HELP = 'run a parameter grid on dask (local cluster or --scheduler), cached per case'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--spec', metavar='FILE.yaml',
                        help='grid, flows_lpm, base, duration, rtol (docs/sweeps.md)')
    parser.add_argument('--grid', metavar='NAME=V1,V2,...', action='append', default=[],
                        help='values of one model parameter (SI units): a list, a range '
                        'START:STOP:COUNT or log:START:STOP:COUNT; repeatable')
    parser.add_argument('--q', metavar='LIST', help='flow rates [L/min], e.g. 10,50,100,500 '
                        'or log:1:500:100')
    parser.add_argument('--set', metavar='NAME=VALUE', action='append', default=[],
                        help='a fixed override for every case; repeatable')
    parser.add_argument('--duration', type=float, help='each run [s] (default 0.2)')
    parser.add_argument('--rtol', type=float, help='relative tolerance (default 1e-6)')
    parser.add_argument('--indicators', action='store_true',
                        help='Lyapunov exponents for the sustained cases, to tell periodic '
                        'from chaotic (costly: rtol 1e-9)')
    parser.add_argument('--no-equilibria', action='store_true',
                        help="leave out each case's equilibrium figures (about half a "
                        "case's cost; a class map does not need them)")
    parser.add_argument('--out', metavar='DIR', default='sweep_out',
                        help='cases.parquet, summary.json and the case cache (default '
                        'sweep_out)')
    add_cluster_options(parser)
    parser.add_argument('--plot', metavar='FILE.png',
                        help='the class map of a two-axis sweep (a parameter against the '
                        'flows, or two parameters at one flow)')
    add_json_option(parser)


def _pairs(items: list[str], option: str, listed: bool = False) -> dict[str, str]:
    """NAME=VALUE (listed: NAME=V1,V2,...) items, each value a number in its unit."""
    from valve_twin.core.params import parse_value
    out = {}
    for item in items:
        name, sep, value = item.partition('=')
        if not sep or not name.strip() or not value.strip():
            raise ParameterError(f'{option} {item!r}: use NAME=VALUE')
        for text in value.split(',') if listed and ':' not in value else [value]:
            if text.strip() and ':' not in text:          # (a range: expand_values checks)
                parse_value(name.strip(), text.strip())   # the name, a number in its unit
        out[name.strip()] = value.strip()
    return out


def build_spec(args: argparse.Namespace):
    """The spec file (if any) with the flags on top."""
    from valve_twin.studies.sweep_spec import expand_values, load_spec, spec_from_mapping
    data = load_spec(_checks.input_file(args.spec, '--spec')).as_dict() \
        if args.spec is not None else {}
    grid = dict(data.get('grid', {}))
    for name, values in _pairs(args.grid, '--grid', listed=True).items():
        grid[name] = list(expand_values(values, f'--grid {name}={values}'))
    data['grid'] = grid
    if args.q is not None:
        data['flows_lpm'] = [_checks.flow(q, '--q')
                             for q in expand_values(args.q, f'--q {args.q!r}')]
    data['base'] = {**data.get('base', {}), **_pairs(args.set, '--set')}
    for key in ('duration', 'rtol'):
        if getattr(args, key) is not None:
            data[key] = getattr(args, key)
    if args.indicators:
        data['indicators'] = True
    if args.no_equilibria:
        data['equilibria'] = False
    return spec_from_mapping(data)


def run(args: argparse.Namespace) -> int:
    _checks.cluster(args.scheduler, args.workers)
    apply_tls(args)
    out = _checks.output_dir(args.out, '--out')
    if args.spec is not None:
        _checks.input_file(args.spec, '--spec')      # before the spec's module loads
    spec = build_spec(args)
    if args.plot is not None:
        from valve_twin.studies.sweep_plot import map_axes
        _checks.output_file(args.plot, '--plot', suffixes=('.png',))
        map_axes(spec)                              # two axes: refused before computing
    from valve_twin.studies.outputs import write_rows, write_summary
    from valve_twin.studies.sweep_engine import run_sweep
    cases = spec.cases()
    result = run_sweep(cases, out / 'cache', scheduler=args.scheduler, workers=args.workers)
    files = [str(write_rows(result.rows, out / 'cases.parquet'))]
    summary = {'spec': spec.as_dict(), 'wall_s': result.wall_s, 'startup_s': result.startup_s,
               'workers': result.workers, 'computed': result.computed,
               'cached': result.cached, 'failed': result.failed,
               'scheduler': args.scheduler or 'local'}
    files.append(str(write_summary({**summary, 'cases': result.rows}, out / 'summary.json')))
    if args.plot is not None:
        from valve_twin.studies.sweep_plot import plot_class_map
        files.append(str(plot_class_map(spec, cases, result.rows, Path(args.plot))))
    if args.json:
        emit_json({'cases': result.rows, **summary, 'files': files})
        return 0
    print(f'{len(cases)} cases: {result.computed} computed on {result.workers} workers in '
          f'{result.wall_s:.2f} s (+{result.startup_s:.1f} s start), {result.cached} from '
          f'the cache, {result.failed} failed')
    for case, row in zip(cases, result.rows, strict=True):
        if row.get('status') != 'ok':
            print(f'  {case.label:40s} ERROR {row.get("error")}')
            continue
        hz = f'{row["dominant_hz"]:.0f} Hz' if row.get('dominant_hz') else ''
        print(f'  {case.label:40s} {row["class"]:17s} {row["motion"]:9s} {hz:>8s} '
              f'p-p {row["amplitude"]:.3f} stroke')
    for f in files:
        print(f'wrote {f}', file=sys.stderr)
    return 0
