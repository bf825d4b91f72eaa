"""Study `opening` (the paper's Fig. 3B-1): time to reach the 1.7 mm stop, and to settle.

Pure module. The baseline valve from rest under flow steps of 10 to 1000 L/min (one sweep,
cached per flow): the first time at the upper stop (located on the dense output) and the
settling time (the last time the lift is more than 1 % of the stroke from its final
value; case_metrics). Writes opening.png, opening.parquet and summary.json.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from valve_twin.studies.outputs import write_rows, write_summary
from valve_twin.studies.sweep_engine import run_sweep
from valve_twin.studies.sweep_spec import SweepSpec

FLOWS_LPM = (10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 80.0, 100.0, 150.0, 190.0, 250.0, 300.0,
             400.0, 500.0, 600.0, 700.0, 800.0, 900.0, 1000.0)
QUICK_FLOWS_LPM = (50.0, 500.0, 1000.0)
DURATION_S = 0.1                 # the slowest (10-30 L/min) settle within ~85 ms


def plot(rows: list[dict[str, Any]], path: Path) -> Path:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7.5, 4.2), constrained_layout=True)
    q = [r['q_lpm'] for r in rows]
    first = [r['t_first_stop_ms'] for r in rows]
    settle = [r['settling_time_ms'] for r in rows]
    ax.semilogy(q, [f if f is not None else float('nan') for f in first], 'o-',
                label='first at the 1.7 mm stop')
    ax.semilogy(q, [s if s is not None else float('nan') for s in settle], 's-',
                label='settled (within 1 % of the stroke)')
    ax.set_xlabel('flow step Q [L/min]')
    ax.set_ylabel('time after the step [ms]')
    ax.grid(alpha=0.3, which='both')
    ax.legend()
    ax.set_title('Opening of the baseline valve (Fig. 3B-1)')
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def run_study(out: Path, *, quick: bool = False, scheduler: str | None = None,
              workers: int | None = None, progress: bool = True) -> dict[str, Any]:
    spec = SweepSpec(grid={}, flows_lpm=QUICK_FLOWS_LPM if quick else FLOWS_LPM,
                     duration=0.02 if quick else DURATION_S)
    result = run_sweep(spec.cases(), out / 'cache', scheduler=scheduler, workers=workers,
                       progress=progress)
    rows = [{'q_lpm': r['q_lpm'], 'class': r.get('class'),
             't_first_stop_ms': None if r.get('t_first_stop') is None
             else r['t_first_stop'] * 1e3,
             'settling_time_ms': None if r.get('settling_time_s') is None
             else r['settling_time_s'] * 1e3, 'max_lift': r.get('max_lift')}
            for r in result.rows]
    files = [str(plot(rows, out / 'opening.png')), str(write_rows(rows, out / 'opening.parquet'))]
    summary = {'study': 'opening', 'quick': quick, 'duration_s': spec.duration, 'rows': rows,
               'wall_s': result.wall_s, 'workers': result.workers,
               'computed': result.computed, 'cached': result.cached, 'failed': result.failed,
               'files': files + [str(out / 'summary.json')]}
    write_summary(summary, out / 'summary.json')
    return summary
