"""`valve-twin indicators`: Lyapunov spectrum, SALI, dominant frequency and class of a run."""

from __future__ import annotations

import argparse

from valve_twin.cli import _checks
from valve_twin.cli._common import (add_json_option, add_param_options,
                                   check_flow_and_duration, emit_json, load_params)
from valve_twin.errors import ParameterError
from valve_twin.studies.defaults import INDICATOR_SAMPLE_RATE_HZ

HELP = 'Lyapunov spectrum, SALI, dominant frequency and class of a run from rest'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--q', type=float, default=10.0, metavar='LPM',
                        help='flow rate stepped on at t = 0 [L/min] (default 10)')
    parser.add_argument('--duration', type=float, default=0.2, metavar='S',
                        help='simulated time [s] (default 0.2)')
    parser.add_argument('--transient', type=float, metavar='S',
                        help='time discarded before the indicators [s] (default: half)')
    parser.add_argument('--rtol', type=float, default=1e-9,
                        help='relative tolerance (default 1e-9: deviation vectors through '
                             'impacts need it, docs/indicators.md)')
    parser.add_argument('--plot', metavar='DIR',
                        help="write lyapunov.png and sali.png (the paper's figures) here")
    add_param_options(parser)
    add_json_option(parser)


def run(args: argparse.Namespace) -> int:
    check_flow_and_duration(args)
    _checks.sample_count(args.duration, INDICATOR_SAMPLE_RATE_HZ, '--duration')
    if args.transient is not None and not 0 <= args.transient < args.duration:
        raise ParameterError(f'--transient = {args.transient} s must lie in [0, duration)')
    if not (1e-12 <= args.rtol <= 1e-3):
        raise ParameterError(f'--rtol = {args.rtol} must lie in [1e-12, 1e-3]')
    if args.plot is not None:
        _checks.output_dir(args.plot, '--plot')
    params = load_params(args)
    from valve_twin.core.flow_input import constant_flow
    from valve_twin.core.model import ValveModel, lpm_to_si
    from valve_twin.studies.indicators import analyse_run

    model = ValveModel(params)
    progress = None
    if not args.json:
        from tqdm import tqdm
        bar = tqdm(total=args.duration, unit='sim s', desc='indicators',
                   bar_format='{l_bar}{bar}| {n:.3f}/{total:.3f} s [{elapsed}<{remaining}]')

        def progress(t: float) -> None:
            bar.n = min(t, args.duration)
            bar.refresh()
    report = analyse_run(model, constant_flow(lpm_to_si(args.q)), args.duration,
                         t_transient=args.transient, rtol=args.rtol, progress=progress)
    if progress is not None:
        bar.close()
    result = report.as_dict()
    result['q_lpm'] = args.q
    if args.plot:
        from valve_twin.io.indicator_figures import plot_indicators
        title = f'Q = {args.q:g} L/min, ' + ', '.join(args.set) if args.set else \
            f'Q = {args.q:g} L/min'
        files = plot_indicators(report.lyapunov.times, report.lyapunov.history,
                                report.sali_times, report.sali_values, args.plot, title=title)
        result['files'] = [str(f) for f in files]
    if args.json:
        emit_json(result)
        return 0
    lam = ', '.join(f'{v:.4g}' for v in report.exponents)
    print(f'class            {report.cls}')
    print(f'exponents [1/s]  {lam}   (sum {report.exponents.sum():.6g}, '
          f'mean tr J {report.trace_average:.6g})')
    print(f'lambda_1 / cycle {report.lambda_1_per_cycle:.3g}')
    print(f'dominant [Hz]    {report.dominant_hz:.1f}   (peak share {report.peak_fraction:.2f})')
    print(f'SALI final / min {report.sali_final:.3g} / {report.sali_min:.3g}')
    for f in result.get('files', []):
        print(f'wrote {f}')
    return 0
