"""`valve-twin fixed-points`: analytic and numerically settled equilibria per flow rate."""

from __future__ import annotations

import argparse

from valve_twin.cli import _checks
from valve_twin.cli._common import (
    add_json_option, add_param_options, emit_json, load_params, parse_flow_list)
from valve_twin.errors import ParameterError
from valve_twin.studies.defaults import SETTLE_RATE_HZ, SETTLE_RTOL, SETTLE_TIME_S

HELP = 'equilibria per flow rate: paper closed form, full-model root, settled state'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--q', default='2,4,8,14,20', metavar='LPM[,LPM...]',
                        help="flow rates in L/min (default: the paper's 2,4,8,14,20)")
    parser.add_argument('--settle-time', type=float, default=SETTLE_TIME_S, metavar='S',
                        help=f'integrate from rest this long [s] (0: skip; default '
                             f'{SETTLE_TIME_S})')
    parser.add_argument('--rtol', type=float, default=SETTLE_RTOL,
                        help=f'relative tolerance of the settling run (default {SETTLE_RTOL})')
    add_param_options(parser)
    add_json_option(parser)


def run(args: argparse.Namespace) -> int:
    flows = parse_flow_list(args.q)
    _checks.finite(args.settle_time, '--settle-time', 's', lo=0.0)
    _checks.sample_count(args.settle_time, SETTLE_RATE_HZ, '--settle-time')
    if not (1e-13 <= args.rtol <= 1e-2):
        raise ParameterError(f'--rtol = {args.rtol} must lie in [1e-13, 1e-2]')
    params = load_params(args)
    from valve_twin.core.model import ValveModel
    from valve_twin.studies.fixed_points import fixed_point_row
    model = ValveModel(params)
    rows = [fixed_point_row(model, q, settle_time=args.settle_time, rtol=args.rtol)
            for q in flows]
    if args.json:
        emit_json({'flows': rows})
        return 0
    print(f'{"Q [L/min]":>9} {"case":12} {"x_an [mm]":>10} {"p_an [bar]":>10} '
          f'{"x_settled":>10} {"p_settled":>10} {"residual":>9} {"max Re(l)":>10} stop')
    for r in rows:
        settled = r.get('settled', {'x': float('nan'), 'p': float('nan')})
        max_re = max(ev[0] for ev in r['eigenvalues'])
        print(f'{r["q_lpm"]:9.4g} {r["analytic"]["case"]:12} {r["analytic"]["x"] * 1e3:10.5f} '
              f'{r["analytic"]["p"] * 1e-5:10.5f} {settled["x"] * 1e3:10.5f} '
              f'{settled["p"] * 1e-5:10.5f} {r["residual"]:9.1e} {max_re:10.4g} '
              f'{r["stop"] or "-"}')
    return 0
