"""Study `chaos` (the paper's Figs. 3C-7a and 3C-7aa): Lyapunov exponents and SALI in time.

Pure module. The paper applies its chaos indicators to the pretension cases whose orbits
look chaotic, F0 = 30 N and 60 N at 10 L/min (its Fig. 3C-5a), over t -> 1 s. Each run:
the Lyapunov spectrum (Benettin, QR) and SALI as the paper defines it, the dominant
frequency and the class (`studies.indicators.analyse_run`, rtol 1e-9). Writes
F0_<N>N/lyapunov.png and sali.png per case, chaos.parquet and summary.json, and
optionally (rrd) the running exponents and SALI as a Rerun recording.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from valve_twin.studies.outputs import write_rows, write_summary

CASES = ((30.0, 10.0), (60.0, 10.0))      # (pretension [N], flow [L/min]), Fig. 3C-5a
DURATION_S = 1.0
QUICK_DURATION_S = 0.05


def run_study(out: Path, *, quick: bool = False, scheduler: str | None = None,
              workers: int | None = None, progress: bool = True,
              rrd: Path | None = None) -> dict[str, Any]:
    """The two runs, their figures and figures of merit; the summary."""
    from tqdm import tqdm
    from valve_twin.core.flow_input import constant_flow
    from valve_twin.core.model import lpm_to_si, ValveModel
    from valve_twin.core.params import ValveParams
    from valve_twin.io.indicator_figures import plot_indicators
    from valve_twin.studies.indicators import analyse_run
    duration = QUICK_DURATION_S if quick else DURATION_S
    rows, files, panels = [], [], {}
    for f0, q in tqdm(CASES, desc='chaos indicators', disable=not progress):
        model = ValveModel(ValveParams().replace(pretension=f0))
        report = analyse_run(model, constant_flow(lpm_to_si(q)), duration)
        folder = out / f'F0_{f0:g}N'
        files += [str(p) for p in plot_indicators(
            report.lyapunov.times, report.lyapunov.history, report.sali_times,
            report.sali_values, folder, title=f'F0 = {f0:g} N, Q = {q:g} L/min')]
        rows.append({'pretension': f0, 'q_lpm': q, **report.as_dict()})
        times, history = report.lyapunov.times, report.lyapunov.history
        panels[f'F0 = {f0:g} N, lambda_i [1/s]'] = {
            f'lambda_{i + 1}': (times, history[:, i]) for i in range(history.shape[1])}
        panels[f'F0 = {f0:g} N, log10 SALI'] = {
            'SALI': (report.sali_times, np.log10(np.maximum(report.sali_values, 1e-300)))}
    files.append(str(write_rows(rows, out / 'chaos.parquet')))
    if rrd is not None:
        from valve_twin.io.rerun_series import save_series
        files.append(str(save_series(rrd, panels, y_label='running exponents, SALI')))
    summary = {'study': 'chaos', 'quick': quick, 'duration_s': duration, 'cases': rows,
               'files': files + [str(out / 'summary.json')]}
    write_summary(summary, out / 'summary.json')
    return summary
