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


def profile_from_config(cfg) -> np.ndarray:
    """Flow spec of a DynoConfig (valve_twin.core.run_config); ParameterError if invalid."""
    loop = cfg.loop == 'true'
    if cfg.profile == 'csv':
        if not cfg.csv_path:
            raise ParameterError('profile csv: csv_path is empty')
        return read_csv_profile(cfg.csv_path, loop=loop)
    if cfg.profile == 'sequence':
        try:
            levels = [float(v) for v in cfg.levels.split(',')]     # '' or '1,,2': refused
        except ValueError:
            raise ParameterError(f'levels = {cfg.levels!r}: expected comma-separated flows '
                                 f'[m^3/s]') from None
        return build_profile('sequence', levels=levels, dwell=cfg.dwell, loop=loop)
    names = {'constant': ('q',), 'step': ('q0', 'q1', 't_step'),
             'ramp': ('q0', 'q1', 't_start', 't_end'),
             'sine': ('amplitude', 'frequency', 'offset', 'phase'),
             'chirp': ('amplitude', 'f0', 'f1', 'duration', 'offset')}[cfg.profile]
    return build_profile(cfg.profile, **{n: getattr(cfg, n) for n in names})
