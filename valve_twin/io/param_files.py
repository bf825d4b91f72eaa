"""Read parameter overrides from YAML files in the ROS 2 params-file layout.

Accepted layouts (the same file works for `--ros-args --params-file` and `--params`)::

    valve_sim:            # or /** (any node)
      ros__parameters:
        mass: 0.0105

or a flat mapping ``{mass: 0.0105}``. Only overrides live in such files, never defaults.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from valve_twin.core.params import field_names
from valve_twin.errors import ParameterError


def read_overrides(path: str | Path) -> dict[str, Any]:
    """Model-parameter overrides in a params YAML; unknown keys raise ParameterError."""
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ParameterError(f'cannot read parameter file {path}: {exc}') from exc
    if not isinstance(doc, dict):
        raise ParameterError(f'{path}: expected a mapping at the top level')
    merged: dict[str, Any] = {}
    nested = [v['ros__parameters'] for v in doc.values()
              if isinstance(v, dict) and 'ros__parameters' in v]
    for block in nested or [doc]:
        merged.update(block)
    known = set(field_names())
    unknown = sorted(set(merged) - known - {'use_sim_time'})
    if unknown:
        raise ParameterError(f'{path}: unknown parameter(s) {", ".join(unknown)}')
    return {k: v for k, v in merged.items() if k in known}
