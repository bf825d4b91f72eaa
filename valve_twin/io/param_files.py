"""Read parameter overrides from YAML files in the ROS 2 params-file layout.

Accepted layouts (the same file works for `--ros-args --params-file` and `--params`)::

    valve_sim:            # or /** (any node)
      ros__parameters:
        mass: 0.0105

or, for the offline verbs only, a flat mapping ``{mass: 0.0105}`` (ROS refuses it: see
`read_ros_params`). Only overrides live in such files, never defaults. A file that is
not text, not YAML, empty or not a mapping is a ParameterError of one line.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from valve_twin.core.params import field_names
from valve_twin.errors import ParameterError

NOT_PARAMS = 'not a ROS params YAML file'


def _load(path: Path) -> dict[str, Any]:
    """The top-level mapping of a params YAML (ParameterError of one line otherwise)."""
    try:
        text = path.read_text(encoding='utf-8')
    except UnicodeDecodeError:
        raise ParameterError(f'{path}: {NOT_PARAMS} (not UTF-8 text)') from None
    except OSError as exc:
        raise ParameterError(f'cannot read parameter file {path}: '
                             f'{exc.strerror or exc}') from None
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f' at line {mark.line + 1}' if mark is not None else ''
        problem = getattr(exc, 'problem', None) or type(exc).__name__
        raise ParameterError(f'{path}: {NOT_PARAMS} (invalid YAML: {problem}{where})') \
            from None
    if doc is None:
        raise ParameterError(f'{path}: {NOT_PARAMS} (it is empty)')
    if not isinstance(doc, dict):
        raise ParameterError(f'{path}: {NOT_PARAMS}: expected a mapping at the top level '
                             f'(node name: ros__parameters: ...), got a '
                             f'{type(doc).__name__}')
    return doc


def read_overrides(path: str | Path) -> dict[str, Any]:
    """Model-parameter overrides in a params YAML; unknown keys raise ParameterError."""
    path = Path(path)
    doc = _load(path)
    merged: dict[str, Any] = {}
    nested = [v['ros__parameters'] for v in doc.values()
              if isinstance(v, dict) and 'ros__parameters' in v]
    for block in nested or [doc]:
        if not isinstance(block, dict):
            raise ParameterError(f'{path}: {NOT_PARAMS}: ros__parameters must be a mapping')
        merged.update(block)
    known = set(field_names())
    unknown = sorted(set(merged) - known - {'use_sim_time'})
    if unknown:
        raise ParameterError(f'{path}: unknown parameter(s) {", ".join(map(str, unknown))}')
    return {k: v for k, v in merged.items() if k in known}


def read_ros_params(path: str | Path) -> dict[str, dict[str, Any]]:
    """{node name: {parameter: value}} of a file in the layout ROS reads (node names,
    optionally under namespaces, each with a ros__parameters mapping); anything else, such
    as a flat mapping, is a ParameterError (ROS would refuse it when a node starts)."""
    path = Path(path)
    nodes: dict[str, dict[str, Any]] = {}

    def walk(mapping: dict, prefix: str) -> None:
        for key, value in mapping.items():
            name = f'{prefix}/{key}'.replace('//', '/')
            if not isinstance(value, dict):
                raise ParameterError(f'{path}: {NOT_PARAMS}: {key!r} is not under a node '
                                     "name's ros__parameters")
            if 'ros__parameters' in value:
                block = value['ros__parameters']
                if not isinstance(block, dict):
                    raise ParameterError(f'{path}: {NOT_PARAMS}: ros__parameters of {name} '
                                         'must be a mapping')
                nodes[name] = dict(block)
            else:
                walk(value, name)

    walk(_load(path), '')
    if not nodes:
        raise ParameterError(f'{path}: {NOT_PARAMS}: no ros__parameters block')
    return nodes
