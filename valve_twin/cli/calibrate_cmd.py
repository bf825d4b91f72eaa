"""`valve-twin calibrate RECORDING --fit NAME[,NAME...] --out DIR`: fit model parameters
to a rig recording (docs/calibration.md)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from valve_twin.cli._common import add_json_option, add_param_options, emit_json

HELP = 'fit model parameters to a rig recording (table, bag or .mcap), with intervals'
DEFAULT_FIT = 'flow_area_factor,damping,pretension,spring_stiffness,bleed_area,compressibility'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('recording', help='rig recording: .csv, .parquet, a bag directory '
                        'or .mcap (docs/calibration.md)')
    parser.add_argument('--fit', default=DEFAULT_FIT, metavar='NAME[,NAME...]',
                        help=f'parameters to fit (default {DEFAULT_FIT}); add '
                        'discharge_law to choose the law too')
    parser.add_argument('--out', required=True, metavar='DIR',
                        help='write params.yaml, summary.json, figures and calibration.rrd '
                        'here (a new or empty directory)')
    parser.add_argument('--mapping', metavar='FILE', help='YAML naming other columns, '
                        'topics, fields or units')
    parser.add_argument('--p-bandwidth', type=float, metavar='HZ',
                        help="the pressure transducer's filter corner [Hz] (default: none)")
    parser.add_argument('--p-order', type=int, default=1, choices=(1, 2),
                        help="the pressure transducer filter's order")
    parser.add_argument('--x-bandwidth', type=float, metavar='HZ',
                        help="the lift transducer's filter corner [Hz] (default: none)")
    parser.add_argument('--no-lift', action='store_true', help='ignore a recorded lift')
    add_param_options(parser)
    add_json_option(parser)


def _check(args: argparse.Namespace):
    from valve_twin.calibrate.fit_names import check_names
    from valve_twin.cli import _checks
    from valve_twin.cli._common import load_params
    _checks.input_file(args.recording, 'recording') if not Path(args.recording).is_dir() \
        else None
    names = check_names([n.strip() for n in args.fit.split(',')])
    for option, value in (('--p-bandwidth', args.p_bandwidth),
                          ('--x-bandwidth', args.x_bandwidth)):
        if value is not None:
            _checks.finite(value, option, 'Hz', lo=0.0, lo_open=True)
    out = Path(args.out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        from valve_twin.errors import ParameterError
        raise ParameterError(f'--out {out}: exists and is not an empty directory')
    _checks.output_dir(str(out), '--out')
    return names, load_params(args), out


def run(args: argparse.Namespace) -> int:
    names, start, out = _check(args)
    import dataclasses

    from valve_twin.calibrate.calibration import calibrate
    from valve_twin.calibrate.fit import MISFIT_SUSPECT
    from valve_twin.io.json_values import jsonable
    from valve_twin.calibrate.rig_data import read_rig
    mapping = {'x': None} if args.no_lift else args.mapping
    rig = read_rig(args.recording, mapping)
    if args.no_lift and args.mapping:
        rig = dataclasses.replace(rig, x=None)
    quiet = args.json

    def progress(text: str) -> None:
        if not quiet:
            print(f'calibrate: {text}', file=sys.stderr, flush=True)

    progress(f'{rig.source}: {rig.n} samples, {rig.duration:.3f} s, pressure at '
             f'{rig.rate_hz:.0f} Hz{", lift recorded" if rig.x is not None else ""}')
    cal = calibrate(rig, names, start, p_bandwidth_hz=args.p_bandwidth, p_order=args.p_order,
                    x_bandwidth_hz=args.x_bandwidth, progress=progress)
    out.mkdir(parents=True, exist_ok=True)
    summary = jsonable(cal.summary())
    (out / 'params.yaml').write_text(cal.params_yaml(), encoding='utf-8')
    from valve_twin.calibrate.report_figures import write_figures
    figures = [p.name for p in write_figures(cal, out)]
    from valve_twin.calibrate.report_rerun import write_rrd
    write_rrd(cal, out / 'calibration.rrd')
    summary['outputs'] = ['params.yaml', 'summary.json', *figures, 'calibration.rrd']
    (out / 'summary.json').write_text(json.dumps(summary, indent=2, allow_nan=False) + '\n',
                                      encoding='utf-8')
    if args.json:
        emit_json(summary)
        return 0
    print(f'{rig.source}: calibrated {", ".join(names)} -> {out}/params.yaml')
    print(f'  {"parameter":22} {"value":>12} {"95 % interval":>28} {"unit":8} informed by')
    for name, entry in summary['parameters'].items():
        if name == 'discharge_law':
            print(f'  {name:22} {entry["value"]:>12} {entry["note"]}')
            continue
        if not entry['identifiable']:
            print(f'  {name:22} {"-":>12} {"not identifiable":>28} {entry["unit"]:8} '
                  f'(kept {entry["start"]:g})')
            continue
        lo, hi = entry['interval_95']
        share = max(entry['informed_by'].items(), key=lambda kv: kv[1], default=('-', 0))
        print(f'  {name:22} {entry["value"]:12.5g} [{lo:12.5g}, {hi:12.5g}] '
              f'{entry["unit"]:8} {share[0]} ({share[1]:.0%})')
    misfit = summary['fit']['residual_std_over_noise']
    print('  residual std / noise std: ' + ', '.join(
        f'{ {"p": "pressure", "x": "lift"}.get(k, k)} {v:.2f}' for k, v in misfit.items()))
    if summary['fit']['suspect']:
        print(f'  SUSPECT: the residuals exceed the sensor noise by more than '
              f'{MISFIT_SUSPECT:g} x (after a second start from the first estimate): the fit '
              'most likely ended in another minimum and its intervals do not hold; start it '
              'elsewhere (--params) or fit fewer parameters')
    for span in summary['held_out']['spans']:
        m, t = span['measured'], span['twin']
        print(f'  held out, chatter {span["span_s"][0]:.3f}-{span["span_s"][1]:.3f} s: '
              f'{m["dominant_hz"]:.0f} Hz measured, {t["dominant_hz"]:.0f} Hz twin')
    return 0
