"""`valve-twin export RECORDING --to FILE`: every telemetry sample of a recording, on sim
time, as a table (.csv, .parquet) or as per-sample channels (.mcap, for Foxglove)."""

from __future__ import annotations

import argparse

from valve_twin.cli._common import add_json_option, emit_json

HELP = ('write a recording at full rate on sim time: .csv/.parquet rows, or an .mcap of '
        'per-sample channels that Foxglove plots')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('path', help='the recording (.mcap, a bag directory, or the first '
                                     'file of a split one)')
    parser.add_argument('--to', required=True, metavar='FILE',
                        help='the export: .csv, .parquet or .mcap (overwritten)')
    add_json_option(parser)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from valve_twin.cli import _checks
    from valve_twin.errors import ParameterError
    from valve_twin.io.export import export, SUFFIXES
    source = _checks.nonempty_path(args.path, 'recording')
    if not source.exists():
        raise ParameterError(f'{args.path}: no recording there')
    target = _checks.output_file(args.to, '--to', suffixes=SUFFIXES)
    if target.resolve() == Path(source).resolve():
        raise ParameterError(f'--to {args.to}: the recording itself (never overwritten)')
    written = export(source, target, progress=not args.json)
    if args.json:
        emit_json(written)
        return 0
    print(f'{written["path"]}: {written["samples"]} samples, '
          f'{written["alarm_changes"]} alarm changes, {written["monitor_reports"]} monitor '
          f'reports' + (f', {written["messages"]} messages' if 'messages' in written else '')
          + f' (recording {written["integrity"]})')
    return 0
