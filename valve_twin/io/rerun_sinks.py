"""The Rerun sinks a run can log to, as the `--rerun` option and the viz node's `sink`
parameter spell them (pure: checks the form, opens nothing).

`none`, `save:PATH.rrd`, `spawn` (a local viewer), `connect[:URL]` (a running viewer;
default rerun+http://127.0.0.1:9876/proxy), `serve[:PORT]` (a gRPC server bound to
127.0.0.1, default port 9876).
"""

from __future__ import annotations

DEFAULT_PORT = 9876     # Rerun's gRPC port, on 127.0.0.1 unless a URL says otherwise


class SinkError(ValueError):
    """A --rerun / sink value that is not one of the documented forms."""


def parse_sink(spec: str) -> tuple[str, str]:
    """'save:run.rrd' -> ('save', 'run.rrd'); checks the form, opens nothing."""
    kind, sep, arg = spec.partition(':')
    if spec in ('none', 'spawn', 'connect', 'serve'):
        return kind, {'connect': f'rerun+http://127.0.0.1:{DEFAULT_PORT}/proxy',
                      'serve': str(DEFAULT_PORT)}.get(kind, '')
    if kind == 'save' and arg:
        return kind, arg
    if kind == 'connect' and arg.startswith(('rerun+http://', 'rerun+https://')):
        return kind, arg
    if kind == 'connect':
        raise SinkError(f'connect:{arg}: the URL must look like '
                        f'rerun+http://HOST:PORT/proxy')
    if kind == 'serve' and arg.isdigit() and 0 < int(arg) < 65536:
        return kind, arg
    if kind == 'serve':
        raise SinkError(f'serve:{arg}: the port must be a number in 1..65535')
    raise SinkError(f'unknown Rerun sink {spec!r}: use none, save:PATH.rrd, spawn, '
                    'connect[:URL] or serve[:PORT]')
