"""Write trajectories as Parquet or CSV, with units in the column names.

Pure I/O module (numpy, pyarrow). Column names: t_s, x_m, v_m_s, p_pa, q_m3_s.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from valve_twin.integrate.trajectory import Trajectory

COLUMNS = ('t_s', 'x_m', 'v_m_s', 'p_pa', 'q_m3_s')


def trajectory_columns(traj: Trajectory) -> dict[str, np.ndarray]:
    """The trajectory as named columns (SI units)."""
    return dict(zip(COLUMNS, (traj.t, traj.x, traj.v, traj.p, traj.q), strict=True))


def write_trajectory(traj: Trajectory, path: str | Path, metadata: dict[str, Any]) -> Path:
    """Write to .parquet (with JSON metadata in the schema) or .csv, chosen by suffix."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    cols = trajectory_columns(traj)
    if path.suffix == '.parquet':
        import pyarrow as pa
        import pyarrow.parquet as pq
        table = pa.table(cols).replace_schema_metadata(
            {'valve_twin': json.dumps(metadata)})
        pq.write_table(table, path)
    elif path.suffix == '.csv':
        np.savetxt(path, np.column_stack(list(cols.values())), delimiter=',',
                   header=','.join(cols), comments='', fmt='%.17g')
    else:
        raise ValueError(f'unsupported output format {path.suffix!r}: use .parquet or .csv')
    return path


def read_trajectory_columns(path: str | Path) -> dict[str, np.ndarray]:
    """Read back the columns written by write_trajectory."""
    path = Path(path)
    if path.suffix == '.parquet':
        import pyarrow.parquet as pq
        table = pq.read_table(path)
        return {name: table[name].to_numpy() for name in table.column_names}
    data = np.genfromtxt(path, delimiter=',', names=True)
    return {name: np.asarray(data[name]) for name in data.dtype.names}
