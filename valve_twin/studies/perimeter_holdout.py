"""Study `perimeter-holdout`: the perimeter S fitted on part of the paper's data, scored on
the rest.

Pure module. `study calibrate` fits S on Tab. 2 (16 cells, linear class at the partly open
equilibrium) and the 2100-2900 Hz band of the pretension oscillations, and the stability
maps then reproduce Tab. 2: an in-sample score. Here the data are split, S (and, as a
second free choice, the discharge law, constant or tanh) is fitted on one part and the
fit is scored on the other.

Data items:

- a Tab. 2 cell's class: the sign of the largest real part of the Jacobian's eigenvalues
  at its primary equilibrium against the paper's class (one error per wrong cell);
- a Tab. 2 cell's frequency: for a cell the model finds unstable, the Hopf frequency
  Im(lambda) / 2 pi inside 2100-2900 Hz, for a cell the paper marks unstable but the
  model does not, no frequency (one error either way);
- a Tab. 1 cell's class, by simulation from rest (case_metrics, 0.2 s, the sustained
  criterion, and the wide reading `unstable or transient_chatter`). Tab. 1 is in no
  calibration, so it is held out from every Tab. 2 fit by construction.

A fit is the set of grid points (S, law) with the fewest training errors; its estimate is
the point of that set nearest to the set's median S (ties: constant law first). Reported
per split: the fitted range, the in-sample errors at the estimate and the held-out
errors at the estimate and over the whole fitted set (best, worst). Writes
paper_diff_holdout.png, holdout_scan.parquet, holdout_splits.parquet and summary.json.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from valve_twin.studies.outputs import write_rows, write_summary

BAND_HZ = (2100.0, 2900.0)
LITERAL_S_M = 0.0301
S_GRID_M = (LITERAL_S_M, *np.round(np.arange(0.10, 0.4001, 0.005), 4))
TAB1_S_GRID_M = tuple(sorted({LITERAL_S_M, 0.205, 0.215, 0.2258, 0.23,
                              *np.round(np.arange(0.05, 0.4001, 0.025), 4).tolist()}))
"""The Tab. 1 scan: coarse, plus the Tab. 2 fit's range, estimate and the default."""
LAWS = ('constant', 'tanh')
QUICK_S_GRID_M = (LITERAL_S_M, 0.15, 0.2258, 0.35)
QUICK_TAB1_S_GRID_M = (0.2258,)
TAB1_DURATION_S = 0.2


def _alpha(perimeter: float) -> float:
    from valve_twin.core.params import ValveParams
    return perimeter / (math.pi * ValveParams().valve_diameter)


def table2_linear(perimeter: float, law: str) -> list[dict[str, Any]]:
    """Tab. 2's 16 cells at perimeter S [m] under a discharge law: the linear class, the
    Hopf frequency [Hz] (None if stable) and whether each item agrees with the paper."""
    from valve_twin.core.equilibria import primary_equilibrium, solve_equilibria
    from valve_twin.core.model import lpm_to_si, ValveModel
    from valve_twin.core.params import ValveParams
    from valve_twin.studies.cases import stability_table_cells
    base = ValveParams().replace(flow_area_factor=_alpha(perimeter), discharge_law=law)
    out = []
    for cell in (c for c in stability_table_cells() if c.table == 2):
        model = ValveModel(base.replace(**cell.overrides))
        eq = primary_equilibrium(solve_equilibria(model, lpm_to_si(cell.q_lpm)))
        lead = eq.eigenvalues[int(np.argmax(eq.eigenvalues.real))]
        unstable = bool(lead.real > 0)
        hz = abs(float(lead.imag)) / (2 * math.pi) if unstable else None
        paper_unstable = cell.paper_class == 'unstable'
        freq_item = unstable or paper_unstable      # a frequency is claimed by either side
        out.append({'name': cell.name, 'pretension': cell.overrides['pretension'],
                    'q_lpm': cell.q_lpm, 'paper_class': cell.paper_class,
                    'linear_class': 'unstable' if unstable else 'stable', 'hopf_hz': hz,
                    'class_ok': unstable == paper_unstable,
                    'freq_item': freq_item,
                    'freq_ok': (not freq_item) or (hz is not None and paper_unstable
                                                   and BAND_HZ[0] <= hz <= BAND_HZ[1])})
    return out


def table1_simulated(perimeter: float, law: str = 'constant',
                     duration: float = TAB1_DURATION_S) -> list[dict[str, Any]]:
    """Tab. 1's 16 cells simulated from rest at perimeter S [m]: class and agreement
    (sustained criterion and the wide reading)."""
    from valve_twin.studies.case_metrics import run_case
    from valve_twin.studies.cases import stability_table_cells
    out = []
    for cell in (c for c in stability_table_cells() if c.table == 1):
        row = run_case({**cell.overrides, 'flow_area_factor': _alpha(perimeter),
                        'discharge_law': law}, cell.q_lpm, duration=duration)
        sustained = row['class'] == 'unstable'
        wide = row['class'] in ('unstable', 'transient_chatter')
        paper = cell.paper_class == 'unstable'
        out.append({'name': cell.name, 'q_lpm': cell.q_lpm, 'paper_class': cell.paper_class,
                    'class': row['class'], 'ok': sustained == paper, 'ok_wide': wide == paper})
    return out


Selector = Callable[[dict[str, Any]], bool]


def errors(cells: list[dict[str, Any]], terms: tuple[str, ...], keep: Selector) -> tuple[int, int]:
    """(errors, items) of the Tab. 2 cells selected by `keep`, over the terms 'class' and
    'freq'."""
    err = items = 0
    for c in (c for c in cells if keep(c)):
        if 'class' in terms:
            items += 1
            err += not c['class_ok']
        if 'freq' in terms and c['freq_item']:
            items += 1
            err += not c['freq_ok']
    return err, items


def _everything(_cell) -> bool:
    return True


def _split(name: str, train_terms, train_keep, test_terms, test_keep) -> dict[str, Any]:
    return {'name': name, 'train': (tuple(train_terms), train_keep),
            'test': (tuple(test_terms), test_keep)}


def splits() -> list[dict[str, Any]]:
    """The Tab. 2 splits: (train terms, train cells) -> (test terms, test cells)."""
    out = [
        _split('in-sample: classes + band on all 16 cells (study calibrate)',
               ('class', 'freq'), _everything, ('class', 'freq'), _everything),
        _split('classes of all 16 -> frequencies', ('class',), _everything, ('freq',),
               _everything),
        _split('the 8 unstable cells (class + frequency) -> the 8 stable cells',
               ('class', 'freq'), lambda c: c['paper_class'] == 'unstable', ('class',),
               lambda c: c['paper_class'] == 'stable'),
        _split('F0 = 0, 30 N -> F0 = 60, 90 N', ('class', 'freq'),
               lambda c: c['pretension'] <= 30, ('class', 'freq'),
               lambda c: c['pretension'] > 30),
        _split('F0 = 60, 90 N -> F0 = 0, 30 N', ('class', 'freq'),
               lambda c: c['pretension'] > 30, ('class', 'freq'),
               lambda c: c['pretension'] <= 30),
        _split('Q = 10, 50 -> Q = 100, 500 L/min', ('class', 'freq'),
               lambda c: c['q_lpm'] <= 50, ('class', 'freq'), lambda c: c['q_lpm'] > 50),
        _split('Q = 100, 500 -> Q = 10, 50 L/min', ('class', 'freq'),
               lambda c: c['q_lpm'] > 50, ('class', 'freq'), lambda c: c['q_lpm'] <= 50),
    ]
    for f0 in (0.0, 30.0, 60.0, 90.0):
        out.append(_split(f'leave out F0 = {f0:g} N', ('class', 'freq'),
                          lambda c, f0=f0: c['pretension'] != f0, ('class', 'freq'),
                          lambda c, f0=f0: c['pretension'] == f0))
    return out


def fit(points: list[tuple[float, str]], score: Callable[[float, str], int]
        ) -> tuple[list[tuple[float, str]], tuple[float, str]]:
    """The grid points with the fewest errors, and the estimate (nearest the median S)."""
    values = {pt: score(*pt) for pt in points}
    best = min(values.values())
    chosen = sorted(pt for pt, v in values.items() if v == best)
    median = float(np.median([s for s, _ in chosen]))
    estimate = min(chosen, key=lambda pt: (abs(pt[0] - median), LAWS.index(pt[1])))
    return chosen, estimate


def evaluate_splits(scan: dict[tuple[float, str], list[dict[str, Any]]]
                    ) -> list[dict[str, Any]]:
    """Each split fitted over the scan's (S, law) points and scored on its held-out part."""
    points = sorted(scan)
    out = []
    for sp in splits():
        (tr_terms, tr_keep), (te_terms, te_keep) = sp['train'], sp['test']
        for laws in (('constant',), LAWS):
            pts = [pt for pt in points if pt[1] in laws]
            def train_score(s, law, terms=tr_terms, keep=tr_keep):
                return errors(scan[s, law], terms, keep)[0]
            chosen, est = fit(pts, train_score)
            tr_err, tr_items = errors(scan[est], tr_terms, tr_keep)
            te_err, te_items = errors(scan[est], te_terms, te_keep)
            te_all = [errors(scan[pt], te_terms, te_keep)[0] for pt in chosen]
            out.append({'split': sp['name'], 'laws_free': list(laws),
                        'fitted_s_min': min(s for s, _ in chosen),
                        'fitted_s_max': max(s for s, _ in chosen),
                        'fitted_points': len(chosen),
                        'fitted_laws': sorted({law for _, law in chosen}),
                        'estimate_s': est[0], 'estimate_law': est[1],
                        'train_errors': tr_err, 'train_items': tr_items,
                        'test_errors': te_err, 'test_items': te_items,
                        'test_errors_best': min(te_all), 'test_errors_worst': max(te_all)})
    return out


def plot(scan_rows: list[dict[str, Any]], tab1_rows: list[dict[str, Any]], path: Path) -> Path:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, (ax2, ax1) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True,
                                   constrained_layout=True)
    for law, style in (('constant', '-'), ('tanh', '--')):
        sel = sorted((r for r in scan_rows if r['law'] == law), key=lambda r: r['perimeter'])
        s = [r['perimeter'] for r in sel]
        ax2.step(s, [r['class_errors'] for r in sel], style, where='mid',
                 label=f'{law}: Tab. 2 classes wrong (of 16)')
        ax2.step(s, [r['freq_errors'] for r in sel], style, where='mid',
                 label=f'{law}: frequency items wrong')
    ax2.set_ylabel('errors')
    ax2.legend(fontsize=7)
    sel = sorted(tab1_rows, key=lambda r: r['perimeter'])
    ax1.plot([r['perimeter'] for r in sel], [r['errors'] for r in sel], 'o-',
             label='Tab. 1 wrong, sustained criterion (of 16)')
    ax1.plot([r['perimeter'] for r in sel], [r['errors_wide'] for r in sel], 's--',
             label='Tab. 1 wrong, with decaying chatter')
    ax1.set_ylabel('errors (simulated, constant law)')
    ax1.set_xlabel('perimeter S [m]')
    ax1.legend(fontsize=7)
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    fig.suptitle("Perimeter S: errors on each part of the paper's data", fontsize=10)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def run_study(out: Path, *, quick: bool = False, scheduler: str | None = None,
              workers: int | None = None, progress: bool = True) -> dict[str, Any]:
    """The Tab. 2 scan (linear, both laws), the Tab. 1 scan (simulated, constant law), the
    splits; the files and the summary."""
    from tqdm import tqdm
    grid = QUICK_S_GRID_M if quick else S_GRID_M
    tab1_grid = QUICK_TAB1_S_GRID_M if quick else TAB1_S_GRID_M
    duration = 0.05 if quick else TAB1_DURATION_S
    scan = {(float(s), law): table2_linear(float(s), law)
            for s, law in tqdm([(s, law) for law in LAWS for s in grid],
                               desc='Tab. 2 linear (S, law)', disable=not progress)}
    scan_rows = [{'perimeter': s, 'law': law,
                  'class_errors': errors(c, ('class',), _everything)[0],
                  'freq_errors': errors(c, ('freq',), _everything)[0],
                  'freq_items': errors(c, ('freq',), _everything)[1]}
                 for (s, law), c in scan.items()]
    tab1_rows = []
    for s in tqdm(tab1_grid, desc='Tab. 1 simulated (S)', disable=not progress):
        cells = table1_simulated(float(s), duration=duration)
        tab1_rows.append({'perimeter': float(s), 'errors': sum(not c['ok'] for c in cells),
                          'errors_wide': sum(not c['ok_wide'] for c in cells),
                          'classes': {c['name']: c['class'] for c in cells}})
    split_rows = evaluate_splits(scan)
    # Tab. 1 fitted alone (simulated, constant law), scored on Tab. 2 (classes + band)
    tab1_fits = []
    for key in ('errors', 'errors_wide'):
        best = min(r[key] for r in tab1_rows)
        chosen = [r['perimeter'] for r in tab1_rows if r[key] == best]
        scores = [errors(scan[s, 'constant'] if (s, 'constant') in scan
                         else table2_linear(s, 'constant'), ('class', 'freq'), _everything)
                  for s in chosen]
        tab1_fits.append({'criterion': 'sustained' if key == 'errors' else 'wide',
                          'train_errors': best, 'train_items': 16, 'fitted_s': chosen,
                          'test_errors_on_tab2': [e for e, _ in scores],
                          'test_items_on_tab2': [n for _, n in scores]})
    out.mkdir(parents=True, exist_ok=True)
    files = [str(plot(scan_rows, tab1_rows, out / 'paper_diff_holdout.png')),
             str(write_rows(scan_rows, out / 'holdout_scan.parquet')),
             str(write_rows(split_rows, out / 'holdout_splits.parquet'))]
    summary = {'study': 'perimeter-holdout', 'quick': quick, 'tab1_duration_s': duration,
               'band_hz': list(BAND_HZ), 'scan': scan_rows, 'tab1_scan': tab1_rows,
               'splits': split_rows, 'tab1_fits': tab1_fits,
               'tab1_at_tab2_fit': [r for r in tab1_rows
                                    if r['perimeter'] in (0.205, 0.215, 0.23)],
               'files': files + [str(out / 'summary.json')]}
    write_summary(summary, out / 'summary.json')
    return summary


if __name__ == '__main__':
    import sys
    target = Path(sys.argv[1] if len(sys.argv) > 1 else 'study_perimeter-holdout')
    result = run_study(target, quick='--quick' in sys.argv)
    for r in result['splits']:
        print(r)
    for r in result['tab1_scan']:
        print(r['perimeter'], r['errors'], r['errors_wide'])
    for r in result['tab1_fits']:
        print(r)
