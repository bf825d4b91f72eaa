"""The `valve-twin` command: one module per verb, each with add_arguments() and run()."""

from __future__ import annotations

import argparse
import importlib
import sys

from valve_twin import __version__
from valve_twin.errors import ValveTwinError

VERBS = {
    'params': 'valve_twin.cli.params_cmd',
    'fixed-points': 'valve_twin.cli.fixed_points_cmd',
    'simulate': 'valve_twin.cli.simulate_cmd',
    'up': 'valve_twin.cli.up_cmd',
    'indicators': 'valve_twin.cli.indicators_cmd',
    'record': 'valve_twin.cli.record_cmd',
    'replay': 'valve_twin.cli.replay_cmd',
    'info': 'valve_twin.cli.info_cmd',
    'export': 'valve_twin.cli.export_cmd',
    'view': 'valve_twin.cli.view_cmd',
    'study': 'valve_twin.cli.study_cmd',
    'sweep': 'valve_twin.cli.sweep_cmd',
    'calibrate': 'valve_twin.cli.calibrate_cmd',
    'track': 'valve_twin.cli.track_cmd',
}


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line (exit status 2), like every other
    error of the command."""

    def error(self, message: str):
        self.exit(2, f'{self.prog}: error: {message} (see {self.prog} --help)\n')


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser of every verb, or with `only`, of that verb alone (the others are
    listed but their modules not imported, so bad input is refused before anything
    heavy loads)."""
    parser = Parser(
        prog='valve-twin', description='Digital twin of a shock-absorber relief valve.')
    parser.add_argument('--version', action='version', version=f'valve_twin {__version__}')
    sub = parser.add_subparsers(dest='verb', metavar='VERB', required=True)
    for name, module_name in VERBS.items():
        if only is not None and name != only:
            sub.add_parser(name)
            continue
        module = importlib.import_module(module_name)
        verb = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(verb)
        verb.set_defaults(run=module.run)
    for name in NODE_VERBS:
        sub.add_parser(name, help=f'run the {name} node (arguments go to it: --ros-args ...)',
                       add_help=False)
    return parser


NODE_VERBS = {'sim': 'valve_twin.nodes.sim_node', 'dyno': 'valve_twin.nodes.dyno_node',
              'monitor': 'valve_twin.nodes.monitor_node', 'viz': 'valve_twin.nodes.viz_node',
              'tracker': 'valve_twin.nodes.tracker_node'}
"""Verbs that run one ROS node; everything after the verb goes to the node (--ros-args)."""


def main(argv: list[str] | None = None) -> int:
    """Entry point of `valve-twin`; returns the process exit status."""
    if argv is None and sys.argv[1:2] == ['up']:    # a Ctrl-C before its graph starts
        from valve_twin.nodes._child import stop_quietly
        stop_quietly()
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] in NODE_VERBS:
        module = importlib.import_module(NODE_VERBS[argv[0]])
        return module.main([f'valve-twin {argv[0]}', *argv[1:]])
    ros_tail = argv[argv.index('--ros-args'):] if '--ros-args' in argv else []
    argv = argv[:len(argv) - len(ros_tail)]
    parser = build_parser(argv[0] if argv and argv[0] in VERBS else None)
    args, extra = parser.parse_known_args(argv)
    if extra:
        parser.error(f'unrecognized arguments: {" ".join(extra)}')
    if ros_tail and not getattr(importlib.import_module(VERBS[args.verb]), 'NODE', False):
        parser.error(f'{args.verb} runs no node: --ros-args is not accepted')
    args.ros_args = ros_tail
    args.raw_argv = argv
    try:
        return args.run(args)
    except ValveTwinError as exc:
        print(f'valve-twin {args.verb}: error: {exc}', file=sys.stderr)
        return 2
    except BrokenPipeError:           # e.g. piped into `head`: not an error of ours
        sys.stderr.close()
        return 0
