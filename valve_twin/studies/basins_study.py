"""Study `basins`: which start-up states (x0, v = 0, p0) of the heavy poppets chatter.

Pure module. For 0.0205 and 0.0305 kg at 50, 75 and 100 L/min, a grid of initial lifts
0-100 um (41; quick 6) and pressures 0-200 kPa (21; quick 3), each a 0.1 s run classed
by `analysis.basins` (the stability maps' criterion); at 100 L/min also a coarse grid
over the whole stroke (18 x 5; skipped when quick). Writes stability_basins.png,
basins.parquet and summary.json.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from valve_twin.studies.outputs import write_rows, write_summary

MASSES = (0.0205, 0.0305)       # [kg]
FLOWS_LPM = (50.0, 75.0, 100.0)
DURATION_S = 0.1


def basin_row(mass: float, q_lpm: float, basin, **extra) -> dict[str, Any]:
    """A map's figures: chatter share, widest chatter lift [um], class counts."""
    chatter_x = basin.x0[(basin.classes == 1).any(axis=0)]
    return {'mass': mass, 'q_lpm': q_lpm, 'chatter_fraction': basin.chatter_fraction,
            'largest_chatter_x0_um': float(chatter_x.max() * 1e6) if chatter_x.size
            else None,
            'transient_chatter': int((basin.labels == 'transient_chatter').sum()),
            'runs': int(basin.classes.size), **extra}


def run_study(out: Path, *, quick: bool = False, scheduler: str | None = None,
              workers: int | None = None, progress: bool = True) -> dict[str, Any]:
    """The class maps, their figure and figures of merit; the summary. One process."""
    from valve_twin.analysis.basins import basin_map
    from valve_twin.analysis.figures import plot_basins
    from valve_twin.core.model import ValveModel
    from valve_twin.core.params import ValveParams
    del scheduler, workers, progress
    clock = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    x0 = np.linspace(0.0, 1e-4, 6 if quick else 41)
    p0 = np.linspace(0.0, 2e5, 3 if quick else 21)
    rows, maps = [], []
    for mass in MASSES:
        model = ValveModel(ValveParams().replace(mass=mass))
        for q_lpm in FLOWS_LPM:
            basin = basin_map(model, q_lpm, x0, p0, duration=DURATION_S)
            rows.append(basin_row(mass, q_lpm, basin, grid='near the seat'))
            maps.append((f'{mass} kg, {q_lpm:g} L/min', basin))
        if not quick:
            full = basin_map(model, 100.0, np.linspace(0.0, model.params.stroke, 18),
                             np.linspace(0.0, 2e5, 5), duration=DURATION_S)
            rows.append(basin_row(mass, 100.0, full, grid='whole stroke'))
    files = [out / 'stability_basins.png']
    plot_basins(maps, files[0])
    files.append(write_rows(rows, out / 'basins.parquet'))
    summary = {'study': 'basins', 'quick': quick, 'duration_s': DURATION_S, 'maps': rows,
               'wall_s': time.perf_counter() - clock,
               'files': [str(f) for f in files] + [str(out / 'summary.json')]}
    write_summary(summary, out / 'summary.json')
    return summary
