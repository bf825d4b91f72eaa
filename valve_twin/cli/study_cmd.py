"""`valve-twin study NAME --out DIR`: reproduce one result of the paper into a folder."""

from __future__ import annotations

import argparse
import importlib
from pathlib import Path

from valve_twin.cli import _checks
from valve_twin.cli._dask_tls import add_cluster_options, apply_tls
from valve_twin.cli._common import add_json_option, emit_json
from valve_twin.errors import ParameterError
from valve_twin.studies.defaults import BIFURCATION_AXES

HELP = 'reproduce a figure or table of the paper (PNG, Parquet, summary.json)'

PARAMETRIC = ('bleed', 'mass', 'pretension', 'stiffness', 'damping', 'compressibility')
"""The keys of studies.parametric.STUDIES (not imported here: it loads the integrator)."""
STUDIES = {
    'bifurcation': 'valve_twin.studies.bifurcation',
    'calibrate': 'valve_twin.studies.calibrate',
    'chaos': 'valve_twin.studies.chaos_study',
    'fixed-points': 'valve_twin.studies.fixed_points_study',
    'opening': 'valve_twin.studies.opening',
    'stability-maps': 'valve_twin.studies.stability_maps',
    'floquet': 'valve_twin.studies.floquet_study',
    'ramps': 'valve_twin.studies.ramps_study',
    'basins': 'valve_twin.studies.basins_study',
    'exponent-bands': 'valve_twin.studies.exponent_bands_study',
    'opening-criterion': 'valve_twin.studies.opening_criterion',
    'damping-heavy': 'valve_twin.studies.damping_heavy',
    'discharge-chaos': 'valve_twin.studies.discharge_chaos',
    'perimeter-holdout': 'valve_twin.studies.perimeter_holdout',
    'physics-options': 'valve_twin.studies.physics_options',
    **{name: 'valve_twin.studies.parametric' for name in PARAMETRIC},
}
"""Implemented studies: name -> module with run_study(out, quick=, scheduler=, workers=)
(the parametric ones: run_parametric(name, out, ...))."""
SWEEP_BASED = ('stability-maps', 'opening', 'bifurcation', *PARAMETRIC)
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
    add_cluster_options(parser, '; for the sweep-based studies: stability-maps, opening, '
                        'bifurcation, the parametric ones')
    parser.add_argument('--param', metavar='NAME',
                        help='study bifurcation: the second axis, one of '
                        f'{", ".join(BIFURCATION_AXES)} (default pretension)')
    parser.add_argument('--range', metavar='LO,HI', dest='param_range',
                        help="study bifurcation: the second axis' range (SI units; "
                        'default: pretension 2,90, mass 0.0005,0.0305, damping 1,100)')
    parser.add_argument('--q-range', metavar='LO,HI',
                        help='study bifurcation: the flows [L/min] (default 1,300; '
                        'geometric when LO > 0)')
    parser.add_argument('--size', metavar='NQ,NP',
                        help='study bifurcation: cells along flow and along the parameter '
                        '(default 100,100; --quick 12,10)')
    add_json_option(parser)


BIFURCATION_OPTIONS = {'param': '--param', 'param_range': '--range', 'q_range': '--q-range',
                       'size': '--size'}


def _pair(text: str, option: str, unit: str) -> tuple[float, float]:
    """'LO,HI' -> (LO, HI): two finite numbers, LO < HI."""
    items = [s.strip() for s in text.split(',')]
    try:
        lo, hi = (float(s) for s in items)
    except ValueError:
        raise ParameterError(f'{option} {text!r}: expected LO,HI ({unit})') from None
    _checks.finite(lo, f'{option} LO', unit)
    _checks.finite(hi, f'{option} HI', unit)
    if not lo < hi:
        raise ParameterError(f'{option} {text!r}: LO must be below HI')
    return lo, hi


def bifurcation_options(args: argparse.Namespace) -> dict:
    """The options of study bifurcation, checked (names, bounds, sizes) before anything
    is computed; ParameterError for one given to another study."""
    given = [opt for key, opt in BIFURCATION_OPTIONS.items()
             if getattr(args, key, None) is not None]
    if args.name != 'bifurcation':
        if given:
            raise ParameterError(f'{given[0]}: only study bifurcation takes it')
        return {}
    from valve_twin.core.params import ValveParams
    param = args.param if args.param is not None else 'pretension'
    if param not in BIFURCATION_AXES:
        raise ParameterError(f'--param {param}: not an axis of study bifurcation; use one '
                             f'of {", ".join(BIFURCATION_AXES)}')
    default_range, spacing, base = BIFURCATION_AXES[param]
    options: dict = {'param': param}
    lo, hi = default_range
    if args.param_range is not None:
        lo, hi = _pair(args.param_range, '--range', 'SI units')
        if spacing == 'geometric' and lo <= 0:
            raise ParameterError(f'--range {args.param_range}: {param} is spaced '
                                 'geometrically, LO must be positive')
        options['param_range'] = (lo, hi)
    for value in (lo, hi):
        ValveParams().replace(**{**base, param: value})   # the bounds: ParameterError
    if args.q_range is not None:
        q_lo, q_hi = _pair(args.q_range, '--q-range', 'L/min')
        _checks.flow(q_lo, '--q-range LO')
        _checks.flow(q_hi, '--q-range HI')
        if q_lo < 0:
            raise ParameterError(f'--q-range {args.q_range}: the flows must not be negative')
        options['q_range'] = (q_lo, q_hi)
    if args.size is not None:
        items = [s.strip() for s in args.size.split(',')]
        if len(items) != 2 or not all(s.isdigit() for s in items):
            raise ParameterError(f'--size {args.size!r}: expected NQ,NP (two whole numbers)')
        n_q, n_p = (int(s) for s in items)
        if not (2 <= n_q <= 1000 and 1 <= n_p <= 1000):
            raise ParameterError(f'--size {args.size}: NQ must lie in 2..1000, NP in 1..1000')
        options['size'] = (n_q, n_p)
    return options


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
    apply_tls(args)
    extra = bifurcation_options(args)
    if args.rrd is not None and args.name not in (*PARAMETRIC, 'chaos'):
        raise ParameterError(f'--rrd: study {args.name} has no curves over time to log '
                             '(its results are maps and tables: see its PNG)')
    if args.rrd is not None:
        _checks.output_file(args.rrd, '--rrd', suffixes=('.rrd',))
    out = _checks.output_dir(args.out if args.out is not None else f'study_{args.name}',
                             '--out')
    module = importlib.import_module(STUDIES[args.name])
    options = {'quick': args.quick, 'scheduler': args.scheduler, 'workers': args.workers,
               **extra}
    if args.rrd:
        options['rrd'] = Path(args.rrd)
    summary = (module.run_parametric(args.name, out, **options) if args.name in PARAMETRIC
               else module.run_study(out, **options))
    if args.json:
        emit_json(summary)
        return 0
    if args.name == 'bifurcation':
        share = summary['agreement']

        def pct(x):
            return 'n/a' if x is None else f'{x:.1%}'
        print(f'study bifurcation ({summary["parameter"]}): of {share["all"]["cells"]} cells '
              f'{pct(share["all"]["share"])} agree with the equilibrium\'s stability '
              f'({pct(share["away"]["share"])} away from the boundaries); '
              f'{len(summary["hopf_curve"])} Hopf points; {summary["computed"]} runs on '
              f'{summary["workers"]} workers in {summary["wall_s"]:.2f} s')
    elif 'agree' in summary:
        print(f'study {args.name}: {summary["agree"]} of {summary["cells_total"]} cells agree '
              f'with the paper ({summary["agree_with_transients"]} counting decaying chatter '
              f'as unstable); {summary["computed"]} computed on {summary["workers"]} workers '
              f'in {summary["wall_s"]:.2f} s')
    else:
        print(f'study {args.name}: done')
    for f in summary['files']:
        print(f'wrote {f}')
    return 0
