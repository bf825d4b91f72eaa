"""Turn a verb's flags into the `--ros-args -p name:=value` of the node it runs."""

from __future__ import annotations

import json
from typing import Any


def ros_params(items: dict[str, Any]) -> list[str]:
    """['-p', 'name:=value', ...]; strings are quoted (ROS reads values as YAML, so a
    path like `2026.mcap` must not turn into a number)."""
    out = []
    for name, value in items.items():
        text = json.dumps(value) if isinstance(value, str) else repr(value)
        out += ['-p', f'{name}:={text}']
    return out


def node_argv(prog: str, items: dict[str, Any], ros_tail: list[str]) -> list[str]:
    """argv of a node's main(): prog, --ros-args with the items, then the user's own
    --ros-args ... (later -p wins in ROS, so the user's come last)."""
    tail = ros_tail[1:] if ros_tail[:1] == ['--ros-args'] else ros_tail
    return [prog, '--ros-args', *ros_params(items), *tail]
