"""Study `basins`: which start-up states (x0, v = 0, p0) of the heavy poppets chatter.

Pure module. For 0.0205 and 0.0305 kg at 50, 75 and 100 L/min, each grid point a 0.1 s
run classed by `analysis.basins` (the stability maps' criterion): initial lifts 0-100 um
(41; quick 6) x pressures 0-200 kPa (21; quick 3) at rest, and initial lifts over the
stroke (18; quick 2) x velocities -3..3 m/s (25; quick 3) at the equilibrium's pressure.
Writes stability_basins.png (lift x pressure) and stability_basins_velocity.png (lift x
velocity), basins.parquet and summary.json.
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
    from valve_twin.analysis.bifurcation import equilibrium_branch
    from valve_twin.analysis.figures import plot_basins
    from valve_twin.core.model import lpm_to_si, ValveModel
    from valve_twin.core.params import ValveParams
    del scheduler, workers, progress
    clock = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    x0 = np.linspace(0.0, 1e-4, 6 if quick else 41)
    p0 = np.linspace(0.0, 2e5, 3 if quick else 21)
    v0 = np.linspace(-3.0, 3.0, 3 if quick else 25)
    rows, maps, fast = [], [], []
    for mass in MASSES:
        model = ValveModel(ValveParams().replace(mass=mass))
        x_stroke = np.linspace(0.0, model.params.stroke, 2 if quick else 18)
        for q_lpm in FLOWS_LPM:
            basin = basin_map(model, q_lpm, x0, p0, duration=DURATION_S)
            rows.append(basin_row(mass, q_lpm, basin, grid='lift x pressure'))
            maps.append((f'{mass} kg, {q_lpm:g} L/min', basin))
            p_eq = float(equilibrium_branch(model.params, [lpm_to_si(q_lpm)]).y(0)[2])
            basin = basin_map(model, q_lpm, x_stroke, v0, axis='v', fixed=p_eq,
                              duration=DURATION_S)
            rows.append(basin_row(mass, q_lpm, basin, grid='lift x velocity'))
            fast.append((f'{mass} kg, {q_lpm:g} L/min', basin))
    files = [out / 'stability_basins.png', out / 'stability_basins_velocity.png']
    plot_basins(maps, files[0])
    plot_basins(fast, files[1])
    files.append(write_rows(rows, out / 'basins.parquet'))
    summary = {'study': 'basins', 'quick': quick, 'duration_s': DURATION_S, 'maps': rows,
               'wall_s': time.perf_counter() - clock,
               'files': [str(f) for f in files] + [str(out / 'summary.json')]}
    write_summary(summary, out / 'summary.json')
    return summary
