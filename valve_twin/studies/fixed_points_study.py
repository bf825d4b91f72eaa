"""Study `fixed-points` (the paper's Fig. 3A-1): analytic vs numerical equilibria over flow.

Pure module. For the paper's flows (2, 4, 8, 14, 20 L/min) each row of
`fixed_points.fixed_point_row`: the paper's closed form (with the corrected Eq. 2A-16),
the full-model root with its residual and eigenvalues, and the state an integration
from rest settles to; over a finer flow grid, the closed form and the root alone (the
lines of the figure). Writes fixed_points.png, fixed_points.parquet, summary.json.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from valve_twin.core.model import ValveModel
from valve_twin.studies.fixed_points import fixed_point_row, SETTLE_TIME_S
from valve_twin.studies.outputs import write_rows, write_summary

PAPER_FLOWS_LPM = (2.0, 4.0, 8.0, 14.0, 20.0)
LINE_FLOWS_LPM = tuple(np.round(np.arange(0.5, 30.01, 0.5), 2))


def plot(rows: list[dict[str, Any]], lines: list[dict[str, Any]], path: Path,
         lift_max: float) -> Path:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, (ax_x, ax_p) = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    q = [r['q_lpm'] for r in lines]
    for ax, key, scale, label in ((ax_x, 'x', 1e3, 'lift x_e [mm]'),
                                  (ax_p, 'p', 1e-5, 'pressure p_e [bar]')):
        ax.plot(q, [r['analytic'][key] * scale for r in lines], '-', color='0.6', lw=3,
                label='closed form (Eq. 2A-14, corrected 2A-16)')
        ax.plot(q, [r['equilibrium'][key] * scale for r in lines], '--', color='C0',
                label='root of the full model')
        ax.plot([r['q_lpm'] for r in rows], [r['settled'][key] * scale for r in rows], 'o',
                color='C3', label=f'integrated from rest, after {rows[0]["settled_after_s"]:g} s')
        ax.set_xlabel('flow Q [L/min]')
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    ax_x.axhline(lift_max * 1e3, color='k', lw=0.8, ls=':')
    ax_x.legend(fontsize=8)
    fig.suptitle('Fixed points of the baseline valve (Fig. 3A-1)')
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def run_study(out: Path, *, quick: bool = False, scheduler: str | None = None,
              workers: int | None = None, progress: bool = True) -> dict[str, Any]:
    """The rows at the paper's flows (integrated), the lines, the files; the summary."""
    from tqdm import tqdm
    model = ValveModel()
    settle = 0.1 if quick else SETTLE_TIME_S
    rows = [fixed_point_row(model, q, settle_time=settle)
            for q in tqdm(PAPER_FLOWS_LPM, desc='fixed points', disable=not progress)]
    lines = [fixed_point_row(model, q, settle_time=0.0)
             for q in (LINE_FLOWS_LPM[::6] if quick else LINE_FLOWS_LPM)]
    out.mkdir(parents=True, exist_ok=True)
    files = [str(plot(rows, lines, out / 'fixed_points.png', model.params.lift_max)),
             str(write_rows([{k: v for k, v in r.items() if k != 'all_equilibria'}
                             for r in rows], out / 'fixed_points.parquet'))]
    summary = {'study': 'fixed-points', 'quick': quick, 'settle_time_s': settle,
               'max_settled_rel_error_x': max(r['settled_rel_error']['x'] for r in rows),
               'max_settled_rel_error_p': max(r['settled_rel_error']['p'] for r in rows),
               'max_residual': max(r['residual'] for r in rows), 'flows': rows,
               'files': files + [str(out / 'summary.json')]}
    write_summary(summary, out / 'summary.json')
    return summary
