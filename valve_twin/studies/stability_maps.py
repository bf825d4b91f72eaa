"""Study `stability-maps`: the paper's Tab. 1 (mass x flow) and Tab. 2 (pretension x flow).

Pure module. The 32 cells run as one sweep (sweep_engine, cached per cell); each cell is
classed by the criterion of case_metrics (docs/REPRODUCTION.md): `unstable` = a sustained
oscillation. The paper's two classes are compared with ours cell by cell, and also with
the wider reading `unstable or transient_chatter` (a decaying chattering sequence), since
the paper does not define its criterion. Writes stability_maps.png, cells.parquet and
summary.json.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from valve_twin.studies.cases import (FLOWS_LPM, stability_table_cells, TABLE1_MASSES_KG,
                                      TABLE2_PRETENSIONS_N)
from valve_twin.studies.case_metrics import DEFAULT_DURATION, DEFAULT_RTOL
from valve_twin.studies.outputs import write_rows, write_summary
from valve_twin.studies.sweep_engine import run_sweep
from valve_twin.studies.sweep_spec import Case

QUICK_DURATION = 0.05     # [s] the reduced form (tests): the same cells, shorter runs


def cells_table(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One dict per cell: table, mass, pretension, q_lpm, class (stable/unstable, or error
    for a cell that failed, which agrees with nothing), the detailed class, the paper's
    class, the dominant frequency and both agreements."""
    from valve_twin.core.params import ValveParams
    base = ValveParams()
    out = []
    for cell, row in zip(stability_table_cells(), rows, strict=True):
        params = base.replace(**cell.overrides)
        detail = row.get('class', 'error') if row.get('status') == 'ok' else 'error'
        ours = {'unstable': 'unstable', 'error': 'error'}.get(detail, 'stable')
        wide = {'unstable': 'unstable', 'transient_chatter': 'unstable',
                'error': 'error'}.get(detail, 'stable')
        out.append({'table': cell.table, 'name': cell.name, 'mass': params.mass,
                    'pretension': params.pretension, 'q_lpm': cell.q_lpm, 'class': ours,
                    'class_detail': detail, 'motion': row.get('motion'),
                    'paper_class': cell.paper_class, 'dominant_hz': row.get('dominant_hz'),
                    'amplitude': row.get('amplitude'), 'rebounds': row.get('rebounds'),
                    'agrees': ours == cell.paper_class,
                    'agrees_with_transients': wide == cell.paper_class})
    return out


def plot(cells: list[dict[str, Any]], path: Path) -> Path:
    """Two maps, our detailed class as colour, the paper's class and the frequency as text."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np
    colours = {'stable': 0, 'transient_chatter': 1, 'unstable': 2, 'error': 3}
    cmap = matplotlib.colors.ListedColormap(['#7fbf7f', '#f2c46d', '#e07060', '#999999'])
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), constrained_layout=True)
    for ax, table, key, values, label in (
            (axes[0], 1, 'mass', TABLE1_MASSES_KG, 'mass m [kg]'),
            (axes[1], 2, 'pretension', TABLE2_PRETENSIONS_N, 'pretension F0 [N]')):
        grid = np.full((len(values), len(FLOWS_LPM)), 3)
        for c in (c for c in cells if c['table'] == table):
            i, j = values.index(c[key]), FLOWS_LPM.index(c['q_lpm'])
            grid[i, j] = colours.get(c['class_detail'], 3)
            hz = f"\n{c['dominant_hz']:.0f} Hz" if c['dominant_hz'] else ''
            mark = ('ok' if c['agrees'] else 'differs') if c['class'] != 'error' else 'failed'
            ax.text(j, i, f"paper: {c['paper_class']}\n{mark}{hz}", ha='center',
                    va='center', fontsize=8)
        ax.imshow(grid, cmap=cmap, vmin=0, vmax=3, aspect='auto')
        ax.set_xticks(range(len(FLOWS_LPM)), [f'{q:g}' for q in FLOWS_LPM])
        ax.set_yticks(range(len(values)), [f'{v:g}' for v in values])
        ax.set_xlabel('flow Q [L/min]')
        ax.set_ylabel(label)
        agree = sum(c['agrees'] for c in cells if c['table'] == table)
        ax.set_title(f'Tab. {table}: {agree} of {len(values) * len(FLOWS_LPM)} cells agree')
    handles = [matplotlib.patches.Patch(color=cmap(v), label=k.replace('_', ' '))
               for k, v in colours.items()]
    fig.legend(handles=handles, loc='lower center', ncol=4, bbox_to_anchor=(0.5, -0.08))
    fig.suptitle("The paper's stability tables. Colour: this model, from rest; text: the "
                 "paper's class, and ok / differs by the sustained-oscillation criterion")
    fig.savefig(path, dpi=120, bbox_inches='tight')
    plt.close(fig)
    return path


def run_study(out: Path, *, quick: bool = False, scheduler: str | None = None,
              workers: int | None = None, progress: bool = True) -> dict[str, Any]:
    """Compute, compare, write the files; the summary (with `cells`)."""
    duration = QUICK_DURATION if quick else DEFAULT_DURATION
    cases = [Case(c.overrides, c.q_lpm, duration, DEFAULT_RTOL) for c in stability_table_cells()]
    result = run_sweep(cases, out / 'cache', scheduler=scheduler, workers=workers,
                       progress=progress)
    cells = cells_table(result.rows)
    files = [str(plot(cells, out / 'stability_maps.png')),
             str(write_rows(cells, out / 'cells.parquet'))]
    summary = {
        'study': 'stability-maps', 'duration_s': duration, 'quick': quick,
        'agree': sum(c['agrees'] for c in cells),
        'agree_with_transients': sum(c['agrees_with_transients'] for c in cells),
        'cells_total': len(cells), 'wall_s': result.wall_s, 'workers': result.workers,
        'computed': result.computed, 'cached': result.cached, 'failed': result.failed,
        'cells': cells}
    files.append(str(out / 'summary.json'))
    summary['files'] = files
    write_summary(summary, out / 'summary.json')
    return summary
