"""The `--rerun SINK` option of the offline verbs (simulate, view): open, log, finish."""

from __future__ import annotations

import signal
import sys

from valve_twin.core.params import ValveParams
from valve_twin.errors import ParameterError


def sink_kind(spec: str) -> tuple[str, str]:
    """The parsed sink, or ParameterError naming the option."""
    from valve_twin.io.rerun_sinks import parse_sink, SinkError
    try:
        return parse_sink(spec)
    except SinkError as exc:
        raise ParameterError(f'--rerun: {exc}') from None


def add_overview_option(parser) -> None:
    parser.add_argument('--overview-hz', type=float, default=None, metavar='HZ',
                        help='Rerun series: the min and max of each 1/HZ s (0 = every '
                        'sample); default: every sample for runs of up to 1.2 million samples '
                        '(60 s at 20 kHz), 1000 beyond')


def open_dashboard(spec: str, lift_max: float = ValveParams.lift_max, config=None):
    """A DashboardLogger on the sink (None for none), with config (a VizConfig, default
    the viz node's); a sink that cannot be opened (a bad directory, a port in use) is a
    ParameterError, not a traceback."""
    kind, _ = sink_kind(spec)
    if kind == 'none':
        return None
    from valve_twin.io.rerun_views import DashboardLogger, open_stream
    try:
        stream = open_stream(spec, lift_max=lift_max)
        return DashboardLogger(stream) if config is None else DashboardLogger(stream, config)
    except (OSError, RuntimeError, ValueError) as exc:
        raise ParameterError(f'--rerun {spec}: cannot open it: {exc}') from None


def finish(logger, spec: str) -> None:
    """Close the stream; a `serve` sink first keeps serving until Ctrl-C (its server ends
    with the stream)."""
    if logger is None:
        return
    kind, port = sink_kind(spec)
    if kind == 'serve':
        print(f'serving on rerun+http://127.0.0.1:{port}/proxy (rerun --connect '
              f'rerun+http://127.0.0.1:{port}/proxy); Ctrl-C to stop', file=sys.stderr,
              flush=True)
        try:
            while True:
                signal.pause()
        except KeyboardInterrupt:
            pass
    logger.close()
