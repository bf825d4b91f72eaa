"""Checks of `valve-twin up`'s files, paths and ids before any process starts.

A node that refuses its input only after the graph is up leaves a traceback in the middle
of the other nodes' output and a run summary that looks like a run; here the same
mistakes are one line (exit status 2) and nothing starts.
"""

from __future__ import annotations

import argparse
from typing import Any

from valve_twin.cli import _checks
from valve_twin.contract import (NODE_DYNO, NODE_MONITOR, NODE_RECORD, NODE_REPLAY, NODE_SIM,
                                 NODE_VIZ)
from valve_twin.errors import ParameterError


def _node_classes() -> dict[str, tuple[type, ...]]:
    """Node name -> the parameter dataclasses it declares as ROS parameters."""
    from valve_twin.core.params import ValveParams
    from valve_twin.core.run_config import DynoConfig, SimConfig
    from valve_twin.io.log_config import RecordConfig, ReplayConfig, VizConfig
    from valve_twin.monitor.config import MonitorConfig
    from valve_twin.nodes._sim_control import SimControl
    return {NODE_SIM: (ValveParams, SimConfig, SimControl), NODE_DYNO: (DynoConfig,),
            NODE_MONITOR: (ValveParams, MonitorConfig), NODE_RECORD: (RecordConfig,),
            NODE_REPLAY: (ReplayConfig,), NODE_VIZ: (VizConfig,)}


def _running(args: argparse.Namespace) -> list[str]:
    nodes = [NODE_REPLAY] if args.replay else [NODE_SIM, NODE_DYNO]
    nodes.append(NODE_MONITOR)
    if args.record is not None:
        nodes.append(NODE_RECORD)
    if args.rerun != 'none':
        nodes.append(NODE_VIZ)
    return nodes


def check_params_file(path: str, running: list[str],
                      namespace: str = '') -> dict[str, dict[str, Any]]:
    """A params file for every node of the graph: the ROS layout, node names of the graph
    (or wildcards), parameters those nodes declare, values within their bounds; nodes in
    a namespace other than the twin's belong to another twin and are left to it, and in a
    namespace a node must be named with it (ROS would not apply /valve_sim there).
    Returns what it sets per running node ({node name: {parameter: value}})."""
    from valve_twin.core.params import field_names
    _checks.input_file(path, '--params')
    classes = _node_classes()
    every = {name for group in classes.values() for cls in group for name in field_names(cls)}
    applied: dict[str, dict[str, Any]] = {name: {} for name in running}
    for node, block in _read(path).items():
        base = node.rsplit('/', 1)[-1]
        ns = namespace.strip('/')
        node_ns = node.strip('/').rpartition('/')[0]
        if '*' not in node and node_ns and node_ns != ns:
            continue              # a node of a twin in another namespace: not this twin's
        if ns and '*' not in node and node.strip('/') != f'{ns}/{base}':
            raise ParameterError(f'--params {path}: node {node!r} is not a node of the twin in '
                                 f'/{ns} (name it /{ns}/{base}, or /** for all)')
        if '*' in node:
            targets = running
        elif base in classes:
            targets = [base]
        else:
            raise ParameterError(f'--params {path}: node {node!r} is not in the graph '
                                 f'(its nodes: {", ".join(classes)}, or /** for all)')
        if 'use_sim_time' in block and not isinstance(block['use_sim_time'], bool):
            raise ParameterError(f'--params {path}: use_sim_time = {block["use_sim_time"]!r} '
                                 'must be true or false')
        values = {k: v for k, v in block.items() if k != 'use_sim_time'}
        known = every if '*' in node else {n for cls in classes[base] for n in field_names(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ParameterError(f'--params {path}: unknown parameter(s) for {node}: '
                                 f'{", ".join(map(str, unknown))}')
        for target in targets:
            for cls in classes[target]:
                mine = {k: v for k, v in values.items() if k in field_names(cls)}
                if target in applied:
                    applied[target].update(_validate(cls, mine, path, node))
    return applied


def _read(path: str) -> dict[str, dict[str, Any]]:
    from valve_twin.io.param_files import read_ros_params
    try:
        return read_ros_params(path)
    except ParameterError as exc:
        raise ParameterError(f'--params {exc}') from None


def _validate(cls: type, values: dict[str, Any], path: str, node: str) -> dict[str, Any]:
    """values as the node reads them (ROS reads 1.0e9 as a number, YAML 1.1 as text),
    checked against cls."""
    from valve_twin.core.params import field_specs
    specs = {spec.name: spec for spec in field_specs(cls)}
    coerced = {}
    for name, value in values.items():
        numeric = specs[name].choices is None and not specs[name].text
        if numeric and isinstance(value, str):
            try:
                value = float(value)
            except ValueError:
                pass                                  # refused below, naming the unit
        if isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        coerced[name] = value
    try:
        cls().replace(**coerced)
    except ParameterError as exc:
        raise ParameterError(f'--params {path} ({node}): {exc}') from None
    return coerced


def check_up(args: argparse.Namespace, twins: list[str] = ()) -> dict[str, dict[str, Any]]:
    """Every path, id and file of `up` (the numbers are checked by run() itself); returns
    what the --params file sets per running node."""
    if args.domain_id is not None:
        _checks.domain_id(args.domain_id)
    if args.namespace:
        _checks.ros_namespace(args.namespace, '--namespace')
    if args.replay_rate is not None and args.replay is None:
        raise ParameterError(f'--replay-rate {args.replay_rate:g}: there is no --replay '
                             'to play')
    if args.record is not None:
        _checks.new_recording(args.record, '--record')
    if args.replay is not None:
        _checks.recording(args.replay, '--replay')
    if args.rerun != 'none':
        from valve_twin.cli._rerun import sink_kind
        sink_kind(args.rerun)
        _checks.rerun_save_target(args.rerun)
    if args.params is not None:
        if twins:                                # each twin's own values, checked by each
            for ns in twins:
                check_params_file(args.params, _running(args), ns)
            return {}
        return check_params_file(args.params, _running(args), args.namespace or '')
    return {}
