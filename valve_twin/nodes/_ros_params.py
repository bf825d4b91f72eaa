"""Declare a parameter dataclass as ROS parameters, and keep it in sync with live changes.

The dataclass is the only source of defaults, units and bounds: each field becomes a ROS
parameter whose descriptor carries its description, unit and range. A change is checked
by rebuilding the dataclass; an invalid value is refused with the dataclass's own reason
and the old value stays.
"""

from __future__ import annotations

from typing import Any, Callable

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from valve_twin.core.params import field_specs, FieldSpec
from valve_twin.errors import ParameterError


def descriptor(spec: FieldSpec, read_only: bool = False) -> ParameterDescriptor:
    """ROS descriptor of one field: description with unit and source, range if bounded;
    read_only for a value the node takes once, at start (a later set is refused)."""
    unit = f' [{spec.unit}]' if spec.unit else ''
    # dynamic typing: a YAML "damping: 10" (an integer) is accepted and checked like 10.0
    desc = ParameterDescriptor(description=f'{spec.doc}{unit}; source: {spec.source}'
                               + ('; read at start' if read_only else ''),
                               dynamic_typing=spec.choices is None and not spec.text,
                               read_only=read_only)
    if spec.text:
        pass
    elif spec.choices is not None:
        desc.additional_constraints = 'one of: ' + ', '.join(spec.choices)
    elif spec.min is not None and spec.max is not None:
        desc.floating_point_range = [FloatingPointRange(
            from_value=float(spec.min), to_value=float(spec.max), step=0.0)]
        if spec.min_open:
            desc.additional_constraints = f'strictly greater than {spec.min:g}'
    return desc


class DataclassParameters:
    """A frozen parameter dataclass bound to a node's ROS parameters.

    `current` is always a valid instance; `check(candidate)` may refuse a change by raising
    ParameterError (for constraints beyond one field); `on_change(new)` runs after an
    accepted change. Overrides from a params file or `-p name:=value` apply at declaration.
    `read_only`: the fields the node reads once, at start (True: all of them); ROS refuses
    a later set of them, so a set that would change nothing never reports success.
    """

    def __init__(self, node: Node, default: Any,
                 on_change: Callable[[Any], None] | None = None,
                 check: Callable[[Any], None] | None = None,
                 read_only: bool | frozenset[str] = frozenset()) -> None:
        self._node = node
        specs = list(field_specs(type(default)))
        self._names = [s.name for s in specs]
        fixed = set(self._names) if read_only is True else set(read_only or ())
        unknown = fixed - set(self._names)
        if unknown:
            raise ValueError(f'read_only names no field of {type(default).__name__}: {unknown}')
        for spec in specs:
            value = getattr(default, spec.name)
            node.declare_parameter(spec.name, value, descriptor(spec, spec.name in fixed))
        values = {name: node.get_parameter(name).value for name in self._names}
        self._check = check
        self.current = self._build(default, values)
        self._on_change = on_change
        node.add_on_set_parameters_callback(self._validate)

    def _build(self, base: Any, values: dict[str, Any]) -> Any:
        coerced = {k: float(v) if isinstance(v, int) and not isinstance(v, bool) else v
                   for k, v in values.items()}
        candidate = base.replace(**coerced)
        if self._check is not None:
            self._check(candidate)
        return candidate

    def _validate(self, params: list[Parameter]) -> SetParametersResult:
        changes = {p.name: p.value for p in params if p.name in self._names}
        if not changes:
            return SetParametersResult(successful=True)
        try:
            candidate = self._build(self.current, changes)
        except (ParameterError, TypeError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.current = candidate
        if self._on_change is not None:
            self._on_change(candidate)
        return SetParametersResult(successful=True)
