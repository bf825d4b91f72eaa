"""`valve-twin view PATH.mcap`: a recording in Rerun, with the twin's dashboard."""

from __future__ import annotations

import argparse

from valve_twin.cli._common import add_json_option, emit_json
from valve_twin.errors import ParameterError

HELP = 'open an MCAP recording in Rerun with the dashboard (or save it as .rrd)'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('path', help='the recording (.mcap, or the base name of a split one)')
    parser.add_argument('--rerun', metavar='SINK', default='spawn',
                        help='spawn (default: a local viewer), save:PATH.rrd, connect[:URL], '
                        'serve[:PORT] (127.0.0.1)')
    add_json_option(parser)


def run(args: argparse.Namespace) -> int:
    from valve_twin.io.mcap_reader import recording_files
    from valve_twin.io.recording_views import log_recording
    from valve_twin.io.rerun_views import DashboardLogger, open_stream, parse_sink, SinkError
    try:
        kind, _ = parse_sink(args.rerun)
    except SinkError as exc:
        raise ParameterError(f'--rerun: {exc}') from None
    if kind == 'none':
        raise ParameterError('--rerun none would show nothing')
    recording_files(args.path)                       # a missing file: a clear error first
    logger = DashboardLogger(open_stream(args.rerun))
    summary = log_recording(args.path, logger)
    logger.close()
    if args.json:
        emit_json({'path': args.path, 'sink': args.rerun, **summary})
    else:
        print(f'{args.path} -> Rerun ({args.rerun}): {summary["samples"]} samples, '
              f'{summary["alarms"]} alarm changes, {summary["figures"]} monitor figures; '
              f'recording {summary["integrity"]}')
        for problem in summary['problems']:
            print(f'  problem: {problem}')
    return 0
