"""`valve-twin up --twin NS --twin NS ...`: several twins in one graph, one `up --namespace
NS` process each (their own launcher, observer and summary), started together once the
numba code is compiled, stopped together on Ctrl-C/SIGTERM; one summary of them all.

Each twin takes every other option of the command; a `--params` file gives each twin its
own values by naming its nodes (`/damper/rebound/valve_sim:`), or all of them (`/**:`).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys

from valve_twin.errors import ParameterError

def twin_argv(argv: list[str]) -> list[str]:
    """`up`'s arguments without the --twin options and --json (each twin gets its own)."""
    out, skip = [], False
    for arg in argv:
        if skip:
            skip = False
        elif arg == '--twin':
            skip = True
        elif not arg.startswith('--twin=') and arg != '--json':
            out.append(arg)
    return out


def check_twins(namespaces: list[str], args) -> None:
    """Distinct, valid namespaces, and no option that belongs to a single twin."""
    from valve_twin.cli import _checks
    for ns in namespaces:
        _checks.ros_namespace(ns, '--twin')
    if len(set(namespaces)) < len(namespaces):
        raise ParameterError(f'--twin {" ".join(namespaces)}: a namespace named twice')
    for option, value in (('--namespace', args.namespace), ('--replay', args.replay),
                          ('--record', args.record)):
        if value:
            raise ParameterError(f'{option} {value}: not with --twin (record several twins '
                                 'with valve-twin record --topics, docs/topics.md)')
    if args.rerun != 'none':
        raise ParameterError(f'--rerun {args.rerun}: not with --twin (one dashboard per twin: '
                             'valve-twin viz in its namespace)')


def run_twins(namespaces: list[str], argv: list[str]) -> tuple[dict, bool]:
    """Run one `up --namespace NS --json` per twin; ({'twins': {NS: summary}}, failed)."""
    compiled = subprocess.run([sys.executable, '-m', 'valve_twin.nodes._compile'])
    if compiled.returncode:
        return {'twins': {}, 'stopped_by': 'compile failed'}, True
    env = dict(os.environ)
    procs = {ns: subprocess.Popen(
        [sys.executable, '-m', 'valve_twin.cli', 'up', '--namespace', ns, '--json',
         *twin_argv(argv)], env=env, stdout=subprocess.PIPE, text=True,
        start_new_session=True) for ns in namespaces}

    def forward(signum, _frame):
        for proc in procs.values():
            if proc.poll() is None:
                proc.send_signal(signum)

    old = {s: signal.signal(s, forward) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        outputs = {ns: proc.communicate()[0] for ns, proc in procs.items()}
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
    twins, failed = {}, False
    for ns, proc in procs.items():
        try:
            twins[ns] = json.loads(outputs[ns])
        except json.JSONDecodeError:
            twins[ns] = {'exit_code': proc.returncode, 'stopped_by': 'no summary'}
        failed |= proc.returncode != 0
    return {'twins': twins, 'exit_codes': {ns: p.returncode for ns, p in procs.items()}}, failed
