"""`valve-twin params`: every model parameter with value, unit, bounds and source."""

from __future__ import annotations

import argparse

from valve_twin.cli._common import add_json_option, add_param_options, emit_json, load_params
from valve_twin.core.params import describe, field_specs

HELP = 'print every model parameter with its value, unit, bounds and source'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_param_options(parser)
    add_json_option(parser)


def run(args: argparse.Namespace) -> int:
    params = load_params(args)
    table = describe(params)
    if args.json:
        emit_json({'params': table, 'perimeter_m': params.perimeter})
        return 0
    specs = {s.name: s for s in field_specs()}
    print(f'{"name":24} {"value":>13} {"unit":8} {"bounds":24} source')
    for name, entry in table.items():
        value = entry['value']
        shown = f'{value:13.6g}' if isinstance(value, float) else f'{value:>13}'
        bounds = ', '.join(entry['choices']) if 'choices' in entry else \
            specs[name].bounds_text()
        print(f'{name:24} {shown} {entry["unit"]:8} {bounds:24} {entry["source"]}')
    print(f'\nperimeter S = alpha pi d_v = {params.perimeter:.6g} m')
    return 0
