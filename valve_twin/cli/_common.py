"""Helpers shared by the `valve-twin` verbs: parameter options, JSON output, flow lists."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any


from valve_twin.cli import _checks
from valve_twin.core.params import ValveParams, parse_assignments, with_overrides
from valve_twin.errors import ParameterError


def add_param_options(parser: argparse.ArgumentParser) -> None:
    """--params FILE (ROS params YAML) and repeatable --set name=value overrides."""
    parser.add_argument('--params', metavar='FILE',
                        help='YAML of parameter overrides (ROS params-file layout)')
    parser.add_argument('--set', metavar='NAME=VALUE', action='append', default=[],
                        help='override one model parameter (SI units); repeatable')


def add_json_option(parser: argparse.ArgumentParser) -> None:
    """--json: print exactly one JSON object on stdout and nothing else."""
    parser.add_argument('--json', action='store_true',
                        help='print one JSON object on stdout instead of a table')


def load_params(args: argparse.Namespace) -> ValveParams:
    """Defaults, then the --params file, then --set overrides (validated)."""
    overrides: dict[str, Any] = {}
    if args.params is not None:
        from valve_twin.io.param_files import read_overrides
        path = _checks.nonempty_path(args.params, '--params')
        try:
            overrides.update(read_overrides(path))
        except ParameterError as exc:
            raise ParameterError(f'--params {exc}' if str(exc).startswith(f'{path}:')
                                 else str(exc)) from None
    overrides.update(parse_assignments(args.set))
    return with_overrides(ValveParams(), overrides)


def check_flow_and_duration(args: argparse.Namespace) -> None:
    """--q [L/min] within the flow bound and --duration [s] positive, or a ParameterError
    naming them."""
    _checks.flow(args.q)
    _checks.finite(args.duration, '--duration', 's', lo=0.0, lo_open=True)


def parse_flow_list(text: str) -> list[float]:
    """'2,4,8' -> [2.0, 4.0, 8.0] (L/min); no empty item, each within the flow bound."""
    return _checks.flow_list(text)


def emit_json(obj: dict[str, Any]) -> None:
    """Write obj as one JSON document on stdout (non-finite numbers become null)."""
    from valve_twin.io.json_values import jsonable
    json.dump(jsonable(obj), sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write('\n')
