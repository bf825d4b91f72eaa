"""`valve-twin simulate`: an offline run from rest, without ROS; writes data and a figure."""

from __future__ import annotations

import argparse
import math

from valve_twin.cli import _checks
from valve_twin.cli._common import (add_json_option, add_param_options,
                                   check_flow_and_duration, emit_json, load_params)
from valve_twin.cli._rerun import add_overview_option, finish, open_dashboard, sink_kind
from valve_twin.contract import OUTPUT_RATE_HZ
from valve_twin.errors import ParameterError

HELP = 'integrate the valve from rest at a flow step and write Parquet/CSV and a PNG'
SOLVERS = ('rodas4', 'scipy-radau')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--q', type=float, default=50.0, metavar='LPM',
                        help='flow rate stepped on at t = 0 [L/min] (default 50)')
    parser.add_argument('--sine', metavar='AMP,FREQ[,OFFSET]',
                        help='instead of --q: a dyno sine, amplitude [L/min], frequency [Hz], '
                             'offset [L/min] (negative half-waves allowed)')
    parser.add_argument('--duration', type=float, default=0.05, metavar='S',
                        help='simulated time [s] (default 0.05)')
    parser.add_argument('--rate', type=float, default=OUTPUT_RATE_HZ, metavar='HZ',
                        help=f'output sample rate [Hz] (default {OUTPUT_RATE_HZ:g})')
    parser.add_argument('--rtol', type=float, default=1e-6, help='relative tolerance')
    parser.add_argument('--solver', choices=SOLVERS, default=SOLVERS[0],
                        help='integrator: rodas4 (default, compiled; RODAS4 where the valve is '
                        'stiff, DOPRI5 where it is not) or scipy-radau (reference)')
    parser.add_argument('--out', metavar='PATH', help='write the trajectory (.parquet or .csv)')
    parser.add_argument('--plot', metavar='PATH', help='write a figure (.png)')
    parser.add_argument('--rerun', metavar='SINK', default='none',
                        help='also log the run to Rerun with the dashboard: save:PATH.rrd, '
                        'spawn, connect[:URL], serve[:PORT] (127.0.0.1) or none')
    add_overview_option(parser)
    add_param_options(parser)
    add_json_option(parser)


def _check(args: argparse.Namespace) -> None:
    """Every option, before anything heavy is imported, computed or written."""
    check_flow_and_duration(args)
    _checks.finite(args.rate, '--rate', 'Hz', lo=0.0, lo_open=True)
    _checks.sample_count(args.duration, args.rate)
    if not (1e-13 <= args.rtol <= 1e-2):
        raise ParameterError(f'--rtol = {args.rtol} must lie in [1e-13, 1e-2]')
    if args.sine is not None:
        _sine_parts(args.sine)
    if args.out is not None:
        _checks.output_file(args.out, '--out', suffixes=('.parquet', '.csv'))
    if args.plot is not None:
        _checks.figure_file(args.plot, '--plot')
    sink_kind(args.rerun)
    _checks.rerun_save_target(args.rerun)
    if args.overview_hz is not None:
        _checks.finite(args.overview_hz, '--overview-hz', 'Hz', lo=0.0, hi=1e6)
        from valve_twin.io.log_config import VizConfig
        VizConfig(sink='none', overview_hz=args.overview_hz)


def _sine_parts(text: str) -> tuple[float, float, float]:
    """AMP [L/min], FREQ [Hz], OFFSET [L/min] of --sine, each in range."""
    try:
        parts = [float(v) for v in text.split(',')]
    except ValueError:
        raise ParameterError(f'--sine expects AMP,FREQ[,OFFSET] numbers, got {text!r}') \
            from None
    if len(parts) not in (2, 3) or not all(math.isfinite(v) for v in parts) or parts[1] <= 0:
        raise ParameterError(f'--sine expects AMP [L/min], FREQ > 0 [Hz] and an optional '
                             f'OFFSET [L/min], got {text!r}')
    amplitude, frequency = parts[0], parts[1]
    offset = parts[2] if len(parts) == 3 else 0.0
    peak = abs(amplitude) + abs(offset)
    if peak > _checks.FLOW_BOUND_LPM:
        raise ParameterError(f'--sine {text}: |AMP| + |OFFSET| = {peak:g} L/min must not '
                             f'exceed {_checks.FLOW_BOUND_LPM:g} L/min')
    _checks.finite(frequency, '--sine FREQ', 'Hz', lo=0.0, hi=1e4, lo_open=True)
    return amplitude, frequency, offset


def _view_config(args: argparse.Namespace):
    from valve_twin.io.rerun_views import offline_config
    return offline_config(args.duration * args.rate + 1, args.overview_hz)


def _flow_spec(args: argparse.Namespace):
    from valve_twin.core.flow_input import constant_flow, sine_flow
    from valve_twin.core.model import lpm_to_si
    if not args.sine:
        return constant_flow(lpm_to_si(args.q))
    amplitude, frequency, offset = _sine_parts(args.sine)
    return sine_flow(lpm_to_si(amplitude), frequency, offset=lpm_to_si(offset))


def run(args: argparse.Namespace) -> int:
    _check(args)
    params = load_params(args)
    import numpy as np
    from valve_twin.core.model import ValveModel
    from valve_twin.core.params import describe
    model = ValveModel(params)
    spec = _flow_spec(args)
    if args.solver == 'rodas4':
        from valve_twin.integrate.session import simulate_rodas
        traj = simulate_rodas(model, spec, args.duration, rate_hz=args.rate, rtol=args.rtol)
    else:
        from valve_twin.core.flow_input import flow_at
        from valve_twin.integrate.reference import simulate_radau
        traj = simulate_radau(model, lambda t: flow_at(t, spec), args.duration,
                              rate_hz=args.rate, rtol=args.rtol)
    files = []
    if args.out:
        from valve_twin.io.tables import write_trajectory
        meta = {'q_lpm': args.q, 'sine': args.sine, 'solver': traj.solver, 'rtol': args.rtol,
                'params': {k: v['value'] for k, v in describe(params).items()}}
        files.append(str(write_trajectory(traj, args.out, meta)))
    if args.plot:
        from valve_twin.io.figures import plot_trajectory
        flow = f'sine {args.sine} (L/min, Hz)' if args.sine else f'Q = {args.q:g} L/min'
        title = f'{flow}, m = {params.mass:g} kg, F0 = {params.pretension:g} N'
        files.append(str(plot_trajectory(traj, args.plot, title=title,
                                         lift_max=params.lift_max)))
    logger = open_dashboard(args.rerun, params.lift_max, _view_config(args))
    if logger is not None:
        logger.trajectory(traj.t, traj.y, traj.q)
        kind, target = sink_kind(args.rerun)
        if kind == 'save':
            files.append(target)
    final = traj.y[-1]
    summary = {
        'final': {'x': final[0], 'v': final[1], 'p': final[2]},
        'max_lift': float(np.max(traj.x)),
        't_first_stop': traj.t_first_stop,
        'steps': traj.stats.steps, 'nfev': traj.stats.nfev, 'njev': traj.stats.njev,
        'wall_s': traj.stats.wall_s, 'rtf': traj.rtf, 'solver': traj.solver,
        'q_lpm': args.q, 'duration_s': traj.duration, 'samples': int(traj.t.size),
        'files': files,
    }
    if args.json:
        emit_json(summary)
        finish(logger, args.rerun)
        return 0
    stop = 'never' if traj.t_first_stop is None else f'{traj.t_first_stop * 1e3:.3f} ms'
    flow = f'sine {args.sine} (L/min, Hz)' if args.sine else f'Q = {args.q:g} L/min'
    print(f'{flow} for {traj.duration:g} s with {traj.solver}: '
          f'{traj.stats.steps} steps, {traj.stats.nfev} f-evals, '
          f'{traj.stats.wall_s:.3f} s wall, RTF {traj.rtf:.3g}')
    print(f'final x = {final[0] * 1e3:.5f} mm, v = {final[1]:.3g} m/s, '
          f'p = {final[2] * 1e-5:.5f} bar; max lift {summary["max_lift"] * 1e3:.4f} mm; '
          f'first at the upper stop: {stop}')
    for f in files:
        print(f'wrote {f}')
    finish(logger, args.rerun)
    return 0
