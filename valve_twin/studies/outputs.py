"""Files a study or sweep writes: the rows as Parquet, summary.json (pure).

Rows are the JSON-ready dicts of case_metrics.run_case (plus sweep bookkeeping); nested
figures are flattened into columns: `param.<name>` for the overrides, `final.x`,
`equilibrium.p`, ...
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq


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


def _clean(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_rows(rows: list[dict[str, Any]], path: str | Path) -> Path:
    """The rows as one Parquet table (columns: the union of the flattened keys)."""
    flat = [flatten(r) for r in rows]
    columns = sorted({k for r in flat for k in r})
    table = pa.table({c: [_clean(r.get(c)) for r in flat] for c in columns})
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(table, path)
    return path


def write_summary(summary: dict[str, Any], path: str | Path) -> Path:
    """summary.json (non-finite numbers as null)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(_json_ready(summary), indent=1, allow_nan=False) + '\n')
    return path


def _json_ready(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_ready(v) for v in obj]
    return _clean(obj)
