"""Study `calibrate`: the fit of the perimeter S = alpha pi d_v that the paper omits.

Pure module. Only the product S enters the model (docs/model.md#perimeter); the paper
gives neither d_v nor alpha. The data points it does give that pin S down without any
ambiguity about transients are its Tab. 2 (16 cells, pretension x flow) and the band of
the pretension oscillations, 2100-2900 Hz: the pretension instabilities are Hopf
bifurcations of the partly open fixed point, so each cell's class is the sign of the
largest real part of the Jacobian's eigenvalues at the equilibrium, and its frequency
the imaginary part of that pair.

Objective, for each S on a grid (d_v fixed, alpha = S / (pi d_v)):

    J(S) = (cells of Tab. 2 whose linear class differs from the paper's)
         + (unstable cells whose Hopf frequency lies outside 2100-2900 Hz)

The calibrated range is the set of grid values with J = 0; its midpoint is the estimate
and its half-width (plus half a grid step) the uncertainty. A simulation check of Tab. 1
and Tab. 2 at the estimate is the stability-maps study. Writes calibration.png,
calibration.parquet and summary.json.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from valve_twin.studies.outputs import write_rows, write_summary

BAND_HZ = (2100.0, 2900.0)          # the paper's pretension chatter band (Sec. 3C-3)
LITERAL_S_M = 0.0301                # pi d_v with d_v from A_p as a circle, alpha = 1
S_GRID_M = (LITERAL_S_M, *np.round(np.arange(0.10, 0.4001, 0.005), 4))
QUICK_S_GRID_M = (LITERAL_S_M, 0.226, 0.35)


def linear_cells(perimeter: float) -> list[dict[str, Any]]:
    """Tab. 2's cells at perimeter S [m]: linear class and Hopf frequency at each."""
    from valve_twin.core.equilibria import primary_equilibrium, solve_equilibria
    from valve_twin.core.model import lpm_to_si, ValveModel
    from valve_twin.core.params import ValveParams
    from valve_twin.studies.cases import stability_table_cells
    base = ValveParams()
    alpha = perimeter / (math.pi * base.valve_diameter)
    out = []
    for cell in (c for c in stability_table_cells() if c.table == 2):
        model = ValveModel(base.replace(flow_area_factor=alpha, **cell.overrides))
        eq = primary_equilibrium(solve_equilibria(model, lpm_to_si(cell.q_lpm)))
        ev = eq.eigenvalues
        lead = ev[int(np.argmax(ev.real))]
        unstable = bool(lead.real > 0)
        out.append({'name': cell.name, 'pretension': cell.overrides['pretension'],
                    'q_lpm': cell.q_lpm, 'paper_class': cell.paper_class,
                    'linear_class': 'unstable' if unstable else 'stable',
                    'max_real_eigenvalue': float(lead.real),
                    'hopf_hz': abs(float(lead.imag)) / (2 * math.pi) if unstable else None,
                    'on_stop': eq.on_stop})
    return out


def objective(cells: list[dict[str, Any]]) -> tuple[int, int]:
    """(class mismatches, unstable cells outside the band)."""
    mismatch = sum(c['linear_class'] != c['paper_class'] for c in cells)
    outside = sum(c['hopf_hz'] is not None and not BAND_HZ[0] <= c['hopf_hz'] <= BAND_HZ[1]
                  for c in cells)
    return mismatch, outside


def plot(rows: list[dict[str, Any]], path: Path, default_s: float, fit) -> Path:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    s = [r['perimeter'] for r in rows]
    fig, (ax_j, ax_f) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True,
                                     constrained_layout=True)
    ax_j.step(s, [r['mismatches'] for r in rows], where='mid', label='Tab. 2 cells wrong')
    ax_j.step(s, [r['outside_band'] for r in rows], where='mid',
              label='Hopf frequency outside 2100-2900 Hz')
    ax_j.set_ylabel('count')
    ax_j.legend()
    ax_f.fill_between([min(s), max(s)], *BAND_HZ, color='0.85', label="paper's band")
    ax_f.plot(s, [r['hopf_min_hz'] for r in rows], 'v-', ms=3, label='lowest Hopf frequency')
    ax_f.plot(s, [r['hopf_max_hz'] for r in rows], '^-', ms=3, label='highest Hopf frequency')
    ax_f.set_ylabel('f [Hz]')
    ax_f.set_xlabel('perimeter S = alpha pi d_v [m]')
    for ax in (ax_j, ax_f):
        ax.axvline(default_s, color='C3', ls='--', lw=1)
        if fit is not None:
            ax.axvspan(fit[0], fit[1], color='C2', alpha=0.15)
        ax.grid(alpha=0.3)
    ax_f.legend(fontsize=8)
    fig.suptitle('Calibration of S against Tab. 2 and the pretension band (green: J = 0, '
                 'red: the default)')
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def run_study(out: Path, *, quick: bool = False, scheduler: str | None = None,
              workers: int | None = None, progress: bool = True) -> dict[str, Any]:
    from tqdm import tqdm
    from valve_twin.core.params import ValveParams
    grid = QUICK_S_GRID_M if quick else S_GRID_M
    rows, cells_at = [], {}
    for s in tqdm(grid, desc='calibrate S', disable=not progress):
        cells = linear_cells(s)
        mismatch, outside = objective(cells)
        freqs = [c['hopf_hz'] for c in cells if c['hopf_hz'] is not None]
        rows.append({'perimeter': float(s), 'mismatches': mismatch, 'outside_band': outside,
                     'objective': mismatch + outside,
                     'hopf_min_hz': min(freqs) if freqs else None,
                     'hopf_max_hz': max(freqs) if freqs else None})
        cells_at[float(s)] = cells
    zero = [r['perimeter'] for r in rows if r['objective'] == 0]
    step = (grid[-1] - grid[-2]) if len(grid) > 1 else 0.0
    fit = (min(zero), max(zero)) if zero else None
    default_s = ValveParams().perimeter
    out.mkdir(parents=True, exist_ok=True)
    files = [str(plot(rows, out / 'calibration.png', default_s, fit)),
             str(write_rows(rows, out / 'calibration.parquet'))]
    estimate = None if fit is None else {
        'perimeter': 0.5 * (fit[0] + fit[1]),
        'uncertainty': 0.5 * (fit[1] - fit[0]) + 0.5 * step,
        'range': list(fit), 'contiguous': len(zero) == round((fit[1] - fit[0]) / step) + 1
        if step else True}
    summary = {
        'study': 'calibrate', 'quick': quick,
        'objective': 'J(S) = Tab. 2 cells whose linear class differs from the paper + '
                     'unstable cells whose Hopf frequency is outside 2100-2900 Hz',
        'data_points': '16 cells of Tab. 2 (class) and the band 2100-2900 Hz (Sec. 3C-3)',
        'grid_m': [float(s) for s in grid], 'estimate': estimate,
        'default_perimeter': default_s,
        'default_in_range': fit is not None and fit[0] <= default_s <= fit[1],
        'scan': rows, 'cells_at_default': linear_cells(default_s),
        'files': files + [str(out / 'summary.json')]}
    write_summary(summary, out / 'summary.json')
    return summary
