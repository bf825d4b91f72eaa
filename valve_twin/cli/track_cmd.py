"""`valve-twin track RECORDING --params FILE`: a rig recording watched against the
calibrated twin; per-window residuals and the model-mismatch alarm
(`valve_twin.calibrate.tracking`, docs/tracking.md)."""

from __future__ import annotations

import argparse
from pathlib import Path

from valve_twin.cli import _checks
from valve_twin.cli._common import add_json_option, add_param_options, emit_json, load_params
from valve_twin.errors import ParameterError

HELP = 'watch a rig recording against the calibrated twin: residuals, mismatch alarm'
TABLES = ('.csv', '.parquet')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('recording', help='the rig recording: a .csv or .parquet table, a '
                        'bag directory or an .mcap file (docs/calibration.md)')
    parser.add_argument('--mapping', metavar='FILE', help='mapping file (YAML) of other '
                        'column or topic names, fields and units')
    parser.add_argument('--window', type=float, default=0.01, metavar='S',
                        help='window of the comparison [s] (default 0.01)')
    parser.add_argument('--learn', type=float, default=0.2, metavar='S',
                        help='learning period from the start [s], the valve taken as the '
                        'calibrated one (default 0.2)')
    parser.add_argument('--out', metavar='DIR', help='write windows.csv (one row per '
                        'window) and summary.json there')
    add_param_options(parser)
    add_json_option(parser)


def _check(args: argparse.Namespace) -> None:
    """Every option, before anything is read or computed."""
    path = _checks.nonempty_path(args.recording, 'recording')
    if path.suffix.lower() in TABLES:
        _checks.input_file(args.recording, 'recording')
    else:
        _checks.recording(args.recording, 'recording')
    if args.params is not None:
        _checks.input_file(args.params, '--params')
    if args.mapping is not None:
        _checks.input_file(args.mapping, '--mapping')
    _checks.finite(args.window, '--window', 's', lo=0.0, hi=10.0, lo_open=True)
    _checks.finite(args.learn, '--learn', 's', lo=0.0, lo_open=True)
    if args.learn < 2 * args.window:
        raise ParameterError(f'--learn = {args.learn:g} s must hold at least two windows '
                             f'(--window = {args.window:g} s)')
    if args.out is not None:
        _checks.output_dir(args.out, '--out')


def summary(res, rig, window_s: float) -> dict:
    """The run as one JSON-able object: windows compared, residual stats, the alarm."""
    import numpy as np
    from valve_twin.calibrate.tracking import RESIDUALS
    compared = res.status == 'compared'
    stats = {}
    for i, name in enumerate(RESIDUALS):
        z = res.z[compared, i]
        z = z[np.isfinite(z)]
        stats[name] = {'windows': int(z.size),
                       'z_rms': float(np.sqrt(np.mean(z ** 2))) if z.size else None,
                       'z_max_abs': float(np.max(np.abs(z))) if z.size else None}
    return {'duration_s': rig.duration, 'samples': rig.n, 'window_s': window_s,
            'windows': int(res.status.size),
            'windows_by_status': {s: int((res.status == s).sum())
                                  for s in sorted(set(res.status.tolist()))},
            'samples_counted': res.counts, 'noise_pa': res.noise, 'spread': res.spread,
            'residuals': stats, 'cusum_max': float(res.cusum.max()) if res.cusum.size else 0.0,
            'alarm_time_s': res.alarm_time, 'alarm_now': bool(res.alarm[-1]) if
            res.alarm.size else False,
            'alarm_changes': [{'t_s': t, 'alarm': on} for t, on in res.changes]}


def _write(out: Path, res, info: dict) -> None:
    import json
    from valve_twin.calibrate.tracking import RESIDUALS
    from valve_twin.io.json_values import jsonable
    out.mkdir(parents=True, exist_ok=True)
    header = ['t0_s', 't1_s', 'status', *(f'r_{n}' for n in RESIDUALS),
              *(f'z_{n}' for n in RESIDUALS), 'cusum', 'bias_pa', 'alarm']
    with open(out / 'windows.csv', 'w') as f:
        f.write('# r_mean, r_rms, bias in Pa; r_freq relative; r_lift in m; z normalised\n')
        f.write(','.join(header) + '\n')
        for k in range(res.status.size):
            row = [repr(float(res.t0[k])), repr(float(res.t1[k])), str(res.status[k]),
                   *(repr(float(v)) for v in res.r[k]), *(repr(float(v)) for v in res.z[k]),
                   repr(float(res.cusum[k])), repr(float(res.bias[k])),
                   str(bool(res.alarm[k])).lower()]
            f.write(','.join(row) + '\n')
    (out / 'summary.json').write_text(json.dumps(jsonable(info), indent=2, allow_nan=False)
                                      + '\n')


def run(args: argparse.Namespace) -> int:
    _check(args)
    params = load_params(args)
    from valve_twin.calibrate.rig_data import read_rig
    from valve_twin.calibrate.tracking import track_rig, TrackerConfig
    rig = read_rig(args.recording, args.mapping)
    config = TrackerConfig(window_s=args.window, learn_s=args.learn)
    if rig.duration < 2 * args.learn:
        raise ParameterError(f'recording {args.recording}: {rig.duration:.3g} s is too short '
                             f'for --learn = {args.learn:g} s and a comparison after it')
    res = track_rig(rig, params, config)
    info = summary(res, rig, args.window)
    if args.out is not None:
        _write(Path(args.out), res, info)
    if args.json:
        emit_json(info)
        return 0
    by = info['windows_by_status']
    print(f'{args.recording}: {rig.duration:.3f} s, {info["windows"]} windows of '
          f'{args.window * 1e3:g} ms: {by.get("compared", 0)} compared, '
          f'{by.get("learning", 0)} learning, {by.get("skipped", 0)} skipped (regimes '
          f'differ), {by.get("transient", 0)} transient, {by.get("failed", 0)} failed')
    print(f'  pressure noise {res.noise:.0f} Pa, sensor offset at the end '
          f'{res.bias[-1]:.0f} Pa')
    for name, st in info['residuals'].items():
        if st['windows']:
            print(f'  {name:5} z: rms {st["z_rms"]:.2f}, max |z| {st["z_max_abs"]:.2f} over '
                  f'{st["windows"]} windows')
    print(f'  mismatch alarm at t = {res.alarm_time:.3f} s' if res.alarm_time is not None
          else '  no mismatch')
    if args.out is not None:
        print(f'  wrote {Path(args.out) / "windows.csv"}, {Path(args.out) / "summary.json"}')
    return 0
