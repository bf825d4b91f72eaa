"""Study `ramps`: brute-force bifurcation diagrams on slow rising and falling flow ramps.

Pure module. The heavy poppets (0.0205 and 0.0305 kg) over 10-300 L/min, each ramp over
1 s and 4 s (quick: 1 s), rising from the equilibrium at 10 L/min and falling from the
step at 300 L/min (`analysis.ramps.hysteresis_loop`); the pretensioned valve (F0 = 30 N)
over 40-70 L/min across its Hopf point, over 0.5 s and 2 s, each ramp from its
equilibrium with the lift raised by 1 %. Writes stability_ramps.png, ramps.parquet and
summary.json.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from valve_twin.studies.outputs import write_rows, write_summary

HEAVY_MASSES = (0.0205, 0.0305)          # [kg]


def _lpm_range(band) -> list[float] | None:
    from valve_twin.core.model import si_to_lpm
    return None if band is None else [float(si_to_lpm(v)) for v in band]


def run_study(out: Path, *, quick: bool = False, scheduler: str | None = None,
              workers: int | None = None, progress: bool = True) -> dict[str, Any]:
    """The ramps, their figure and figures of merit; the summary. One process."""
    from valve_twin.analysis.bifurcation import equilibrium_branch
    from valve_twin.analysis.figures import plot_ramps
    from valve_twin.analysis.ramps import bistable_range, flow_ramp, hysteresis_loop
    from valve_twin.core.model import lpm_to_si, ValveModel
    from valve_twin.core.params import ValveParams
    del scheduler, workers, progress
    clock = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows, pairs = [], []
    heavy_durations = (1.0,) if quick else (1.0, 4.0)
    for mass in HEAVY_MASSES:
        model = ValveModel(ValveParams().replace(mass=mass))
        for duration in heavy_durations:
            up, down = hysteresis_loop(model, 10.0, 300.0, duration)
            rows.append({'case': f'mass {mass} kg', 'duration_s': duration,
                         'rising_oscillates_lpm': _lpm_range(up.oscillating_range()),
                         'falling_oscillates_lpm': _lpm_range(down.oscillating_range()),
                         'bistable_lpm': bistable_range(up, down)})
            if duration == heavy_durations[-1]:
                pairs.append((f'm = {mass} kg, 10-300 L/min over {duration:g} s', up, down))
    params = ValveParams().replace(pretension=30.0)
    model = ValveModel(params)
    kick = np.array([1.01, 1.0, 1.0])
    y_lo = equilibrium_branch(params, [lpm_to_si(40.0)]).y(0) * kick
    y_hi = equilibrium_branch(params, [lpm_to_si(70.0)]).y(0) * kick
    hopf_durations = (0.5,) if quick else (0.5, 2.0)
    for duration in hopf_durations:
        up = flow_ramp(model, lpm_to_si(40.0), lpm_to_si(70.0), duration, y0=y_lo, hold=0.05)
        down = flow_ramp(model, lpm_to_si(70.0), lpm_to_si(40.0), duration, y0=y_hi,
                         hold=0.05)
        rows.append({'case': 'pretension 30 N', 'duration_s': duration,
                     'rising_oscillates_lpm': _lpm_range(up.oscillating_range()),
                     'falling_oscillates_lpm': _lpm_range(down.oscillating_range()),
                     'bistable_lpm': bistable_range(up, down)})
        if duration == hopf_durations[-1]:
            pairs.append((f'F0 = 30 N, 40-70 L/min over {duration:g} s', up, down))
    files = [out / 'stability_ramps.png']
    plot_ramps(pairs, files[0])
    files.append(write_rows(rows, out / 'ramps.parquet'))
    summary = {'study': 'ramps', 'quick': quick, 'ramps': rows,
               'wall_s': time.perf_counter() - clock,
               'files': [str(f) for f in files] + [str(out / 'summary.json')]}
    write_summary(summary, out / 'summary.json')
    return summary
