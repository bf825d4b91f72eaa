"""`valve-twin view PATH`: a recording (a bag directory or an MCAP file) in Rerun, with
the twin's dashboard."""

from __future__ import annotations

import argparse

from valve_twin.cli._common import add_json_option, emit_json
from valve_twin.cli._rerun import add_overview_option, finish, open_dashboard, sink_kind
from valve_twin.errors import ParameterError

HELP = 'open a recording (bag or .mcap) in Rerun with the dashboard (or save it as .rrd)'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('path', help='the recording: a bag directory, a .mcap file (the '
                        'first of a split: the whole split), or the base name of a split')
    parser.add_argument('--rerun', metavar='SINK', default='spawn',
                        help='spawn (default: a local viewer), save:PATH.rrd, connect[:URL], '
                        'serve[:PORT] (127.0.0.1)')
    add_overview_option(parser)
    add_json_option(parser)


def run(args: argparse.Namespace) -> int:
    from valve_twin.cli import _checks
    if sink_kind(args.rerun)[0] == 'none':
        raise ParameterError('--rerun none would show nothing')
    _checks.rerun_save_target(args.rerun)
    _checks.recording(args.path, 'recording')       # a missing file: a clear error first
    if args.overview_hz is not None:
        _checks.finite(args.overview_hz, '--overview-hz', 'Hz', lo=0.0, hi=1e6)
    from valve_twin.io.recording_views import log_recording
    from valve_twin.io.rerun_views import offline_config
    offline_config(None, args.overview_hz)           # a bad --overview-hz: an error first
    logger = open_dashboard(args.rerun)
    try:
        summary = log_recording(args.path, logger, args.overview_hz)
    except BaseException:
        logger.close()
        raise
    if args.json:
        emit_json({'path': args.path, 'sink': args.rerun, **summary})
    else:
        print(f'{args.path} -> Rerun ({args.rerun}): {summary["samples"]} samples, '
              f'{summary["alarms"]} alarm changes, {summary["figures"]} monitor figures; '
              f'recording {summary["integrity"]}')
        for problem in summary['problems']:
            print(f'  problem: {problem}')
    finish(logger, args.rerun)
    return 0
