"""`valve-twin study NAME --out DIR`: reproduce one result of the paper into a folder."""

from __future__ import annotations

import argparse
import importlib
from pathlib import Path

from valve_twin.cli import _checks
from valve_twin.cli._common import add_json_option, emit_json
from valve_twin.errors import ParameterError

HELP = 'reproduce a figure or table of the paper (PNG, Parquet, summary.json)'

PARAMETRIC = ('bleed', 'mass', 'pretension', 'stiffness', 'damping', 'compressibility')
"""The keys of studies.parametric.STUDIES (not imported here: it loads the integrator)."""
STUDIES = {
    'calibrate': 'valve_twin.studies.calibrate',
    'chaos': 'valve_twin.studies.chaos_study',
    'fixed-points': 'valve_twin.studies.fixed_points_study',
    'opening': 'valve_twin.studies.opening',
    'stability-maps': 'valve_twin.studies.stability_maps',
    **{name: 'valve_twin.studies.parametric' for name in PARAMETRIC},
}
"""Implemented studies: name -> module with run_study(out, quick=, scheduler=, workers=)
(the parametric ones: run_parametric(name, out, ...))."""
SWEEP_BASED = ('stability-maps', 'opening', *PARAMETRIC)
"""The studies that run on dask (--scheduler, --workers); the others compute in-process."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('name', metavar='NAME',
                        help=f'one of: {", ".join(STUDIES)}')
    parser.add_argument('--out', metavar='DIR', help='output folder (default study_<NAME>)')
    parser.add_argument('--rrd', metavar='PATH.rrd',
                        help='also save the curves as a Rerun recording (the parametric '
                        'studies and chaos)')
    parser.add_argument('--quick', action='store_true',
                        help='a reduced form (shorter runs) that checks the pipeline')
    parser.add_argument('--scheduler', metavar='tcp://HOST:PORT',
                        help='an existing dask scheduler (default: a local cluster; for the '
                        'sweep-based studies: stability-maps, opening, the parametric ones)')
    parser.add_argument('--workers', type=int, metavar='N',
                        help='local cluster: worker processes (default: one per core)')
    add_json_option(parser)


def run(args: argparse.Namespace) -> int:
    if args.name not in STUDIES:
        raise ParameterError(f'study {args.name!r} is not a study; available: '
                             f'{", ".join(STUDIES)}')
    _checks.workers(args.workers)
    if args.scheduler is not None or args.workers is not None:
        option = '--scheduler' if args.scheduler is not None else '--workers'
        if args.name not in SWEEP_BASED:
            raise ParameterError(f'{option}: study {args.name} runs in this process (only '
                                 f'{", ".join(SWEEP_BASED)} run on dask)')
    _checks.cluster(args.scheduler, args.workers)
    if args.rrd is not None and args.name not in (*PARAMETRIC, 'chaos'):
        raise ParameterError(f'--rrd: study {args.name} has no curves over time to log '
                             '(its results are maps and tables: see its PNG)')
    if args.rrd is not None:
        _checks.output_file(args.rrd, '--rrd', suffixes=('.rrd',))
    out = _checks.output_dir(args.out if args.out is not None else f'study_{args.name}',
                             '--out')
    module = importlib.import_module(STUDIES[args.name])
    options = {'quick': args.quick, 'scheduler': args.scheduler, 'workers': args.workers}
    if args.rrd:
        options['rrd'] = Path(args.rrd)
    summary = (module.run_parametric(args.name, out, **options) if args.name in PARAMETRIC
               else module.run_study(out, **options))
    if args.json:
        emit_json(summary)
        return 0
    if 'agree' in summary:
        print(f'study {args.name}: {summary["agree"]} of {summary["cells_total"]} cells agree '
              f'with the paper ({summary["agree_with_transients"]} counting decaying chatter '
              f'as unstable); {summary["computed"]} computed on {summary["workers"]} workers '
              f'in {summary["wall_s"]:.2f} s')
    else:
        print(f'study {args.name}: done')
    for f in summary['files']:
        print(f'wrote {f}')
    return 0
