"""Measured dyno profiles from CSV: columns time [s] and flow [L/min], to a flow spec.

The first row may be a header. Values are interpolated linearly, held beyond the ends,
or repeated with the file's duration when loop=True.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from valve_twin.core.model import lpm_to_si
from valve_twin.core.profiles import build_profile
from valve_twin.errors import ParameterError


def read_csv_profile(path: str | Path, *, loop: bool = False) -> np.ndarray:
    """Flow spec from a CSV of (time s, flow L/min) rows."""
    path = Path(path)
    try:
        data = np.genfromtxt(path, delimiter=',', comments='#', dtype=float)
    except (OSError, ValueError) as exc:
        raise ParameterError(f'cannot read profile {path}: {exc}') from exc
    data = np.atleast_2d(data)
    data = data[~np.isnan(data).all(axis=1)]              # a header row reads as NaN
    if data.ndim != 2 or data.shape[1] < 2 or data.shape[0] < 2 or np.isnan(data).any():
        raise ParameterError(f'{path}: expected rows of "time [s], flow [L/min]", '
                             f'at least two, all numbers')
    times, flows = data[:, 0], lpm_to_si(data[:, 1])
    period = float(times[-1] - times[0]) if loop else 0.0
    return build_profile('table', times=times, values=flows, period=period)
