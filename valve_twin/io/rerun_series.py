"""A study's curves as a saved Rerun recording: panels of series on a time axis (pure).

One recording, one time-series view per panel (a grid, sent as the blueprint), one
series per curve: `save_series(path, {'Q = 10 L/min': {'c = 1': (t, x), ...}, ...},
y_label='lift x [mm]')`. Times in seconds on the `sim_time` timeline; the values as
given (already in the plotted unit).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from valve_twin.io.rerun_views import TIMELINE


def _slug(text: str) -> str:
    return re.sub(r'[^A-Za-z0-9_.-]+', '_', text).strip('_') or 'series'


def save_series(path: str | Path, panels: dict[str, dict[str, tuple[np.ndarray, np.ndarray]]],
                *, y_label: str, application_id: str = 'valve_twin_study') -> Path:
    """Write the panels to path (.rrd) with a grid blueprint; returns the path."""
    import rerun as rr
    import rerun.blueprint as rrb
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    stream = rr.RecordingStream(application_id)
    views = [rrb.TimeSeriesView(origin=f'/{_slug(name)}', name=f'{name}: {y_label}')
             for name in panels]
    stream.set_sinks(rr.FileSink(str(path)),
                     default_blueprint=rrb.Blueprint(rrb.Grid(*views), collapse_panels=True))
    try:
        for panel, curves in panels.items():
            for label, (t, y) in curves.items():
                entity = f'{_slug(panel)}/{_slug(label)}'
                stream.log(entity, rr.SeriesLines(names=label), static=True)
                ok = np.isfinite(y)
                stream.send_columns(entity, indexes=[rr.TimeColumn(TIMELINE, duration=t[ok])],
                                    columns=rr.Scalars.columns(scalars=np.asarray(y)[ok]))
        stream.flush(timeout_sec=60.0)
    finally:
        stream.disconnect()
    return path
