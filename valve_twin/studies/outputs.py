"""Files a study or sweep writes: the rows as Parquet, summary.json (pure).

Rows are the JSON-ready dicts of case_metrics.run_case (plus sweep bookkeeping); nested
figures are flattened into columns: `param.<name>` for the overrides, `final.x`,
`equilibrium.p`, ...
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from valve_twin.io.json_values import jsonable


def flatten(row: dict[str, Any]) -> dict[str, Any]:
    """{'overrides': {'mass': 1}, 'final': {'x': 2}} -> {'param.mass': 1, 'final.x': 2}."""
    out: dict[str, Any] = {}
    for key, value in row.items():
        prefix = 'param' if key == 'overrides' else key
        if isinstance(value, dict):
            for sub, v in value.items():
                out[f'{prefix}.{sub}'] = v
        elif value is not None or key not in out:
            out[key] = value
    return out


def write_rows(rows: list[dict[str, Any]], path: str | Path) -> Path:
    """The rows as one Parquet table (columns: the union of the flattened keys)."""
    flat = [flatten(r) for r in rows]
    columns = sorted({k for r in flat for k in r})
    table = pa.table({c: [jsonable(r.get(c)) for r in flat] for c in columns})
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(table, path)
    return path


def write_summary(summary: dict[str, Any], path: str | Path) -> Path:
    """summary.json (non-finite numbers as null)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(jsonable(summary), indent=1, allow_nan=False) + '\n')
    return path

