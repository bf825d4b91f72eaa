"""How `sweep` and the dask-based studies reach an existing scheduler: over TLS, or in the
clear only on this machine.

A dask scheduler runs whatever its clients send (pickled functions), so one beyond this
machine must not be reached in the clear: `--scheduler tcp://HOST:PORT` is refused for a
HOST that is not a loopback address (an ssh tunnel to 127.0.0.1 is the clear-text way),
and `tls://HOST:PORT` takes the client's certificate, key and the CA that signed the
scheduler's (`--tls-ca-file`, `--tls-cert`, `--tls-key`; or dask's own
`distributed.comm.tls` configuration), with encryption required.
"""

from __future__ import annotations

import argparse
import ipaddress

from valve_twin.cli import _checks
from valve_twin.errors import ParameterError

TLS_OPTIONS = (('--tls-ca-file', 'ca-file', 'the CA certificate (PEM) that signed the '
                "scheduler's"),
               ('--tls-cert', 'client.cert', "this client's certificate (PEM)"),
               ('--tls-key', 'client.key', "this client's private key (PEM)"))


def add_cluster_options(parser: argparse.ArgumentParser, scope: str = '') -> None:
    """--scheduler, --tls-ca-file, --tls-cert, --tls-key and --workers of a verb that
    runs on dask (scope: which of its forms do, for the help)."""
    parser.add_argument('--scheduler', metavar='tls://HOST:PORT',
                        help=f'an existing dask scheduler (default: a local cluster{scope}): '
                        'tls:// with --tls-*, or tcp:// on this machine only')
    for option, _, text in TLS_OPTIONS:
        parser.add_argument(option, metavar='FILE.pem', help=f'with tls://: {text}')
    parser.add_argument('--workers', type=int, metavar='N',
                        help='local cluster: worker processes (default: one per core)')


def _loopback(host: str) -> bool:
    host = host.strip('[]')
    if host == 'localhost':
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def apply_tls(args: argparse.Namespace) -> None:
    """Check the scheduler's scheme against the TLS options and, for tls://, put the files
    into dask's configuration (encryption required) before any client connects."""
    given = {key: getattr(args, option[2:].replace('-', '_'))
             for option, key, _ in TLS_OPTIONS}
    scheduler = args.scheduler
    if scheduler is None:
        if any(given.values()):
            raise ParameterError('--tls-ca-file, --tls-cert, --tls-key: only with '
                                 '--scheduler tls://HOST:PORT')
        return
    scheme, _, rest = scheduler.partition('://')
    host = rest.rpartition(':')[0]
    if scheme == 'tcp':
        if any(given.values()):
            raise ParameterError(f'--scheduler {scheduler}: the --tls-* files are for a '
                                 'tls:// scheduler')
        if not _loopback(host):
            raise ParameterError(
                f'--scheduler {scheduler}: a dask scheduler runs whatever its clients send, '
                'so one beyond this machine is reached over tls:// (--tls-ca-file, '
                '--tls-cert, --tls-key) or through an ssh tunnel to 127.0.0.1, not in the '
                'clear')
        return
    import dask                                    # (a tls:// scheduler: dask is next)
    configured = dask.config.get('distributed.comm.tls.ca-file', None)
    if not any(given.values()) and configured:
        dask.config.set({'distributed.comm.require-encryption': True})
        return                                     # the user's own dask TLS configuration
    missing = [option for option, key, _ in TLS_OPTIONS if not given[key]]
    if missing:
        raise ParameterError(f'--scheduler {scheduler}: give {", ".join(missing)} (PEM '
                             'files) for a tls:// scheduler')
    settings = {'distributed.comm.require-encryption': True}
    for option, key, _ in TLS_OPTIONS:
        settings[f'distributed.comm.tls.{key}'] = str(_checks.input_file(given[key], option))
    dask.config.set(settings)
