"""Study `discharge-chaos`: does the discharge law decide chaos vs periodic at F0 = 30-90 N?

Pure module. The paper reads its pretension orbits at 10 L/min (F0 = 30 and 60 N) as
"ordered and periodic" after transient chaos; with the default constant discharge
coefficient the twin finds a positive largest Lyapunov exponent there (about one e-fold
per period). The paper says its coefficients must capture the laminar-turbulent
transition but gives no law; the model offers `discharge_law = constant` (the default)
and `tanh` (C_d = C_d,max tanh(2 lambda / lambda_crit), docs/model.md#discharge). This
study classes the pretension cells F0 = 30, 60, 90 N at 10 and 50 L/min under each law
with the project's own tools:

- case_metrics.run_case (0.2 s, rtol 1e-6): sustained or not, spectral motion;
- indicators.analyse_run (rtol 1e-9, exponents over the second half): lambda_1 per
  dominant period and the motion (periodic / chaotic / fixed_point, threshold
  CHAOS_PER_CYCLE_LONG_RUN = 0.02);
- seat strikes: the share of the lift's oscillation minima (local minima, second half,
  200 kHz samples) that come within SEAT_BAND of the seat; where it is not zero the
  orbit impacts the seat, so a seat restitution law would act on it.

The tanh law is also run with lambda_crit = 500 and 2000 on the 10 L/min cells (the
value 1000 is the literature's common one, not the authors'). Writes
paper_diff_discharge.png, discharge_chaos.parquet and summary.json.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from valve_twin.studies.outputs import write_rows, write_summary

CELLS = ((30.0, 10.0), (60.0, 10.0), (90.0, 10.0), (30.0, 50.0), (60.0, 50.0), (90.0, 50.0))
"""(pretension [N], flow [L/min]): the paper's chaos cases and the other irregular cells."""
LAWS = (('constant', 1000.0), ('tanh', 1000.0))
SENSITIVITY_LAWS = (('tanh', 500.0), ('tanh', 2000.0))     # on the 10 L/min cells only
QUICK_CELLS = ((30.0, 10.0),)
DURATION_S = 0.2
QUICK_DURATION_S = 0.06
SEAT_RATE_HZ = 200_000.0     # [Hz] samples for the seat strikes: ~100 per 2 kHz period
SEAT_BAND = 1.7e-7           # [m] 1e-4 of the stroke, the rebound depth of case_metrics


def seat_strikes(x: np.ndarray, band: float = SEAT_BAND, x1: float = 0.0) -> tuple[int, int]:
    """(oscillation minima of the lift x [m], those within band [m] of the seat x1)."""
    inner = x[1:-1]
    minima = (inner <= x[:-2]) & (inner < x[2:])
    lows = inner[minima]
    return int(lows.size), int(np.count_nonzero(lows <= x1 + band))


def classify_cell(pretension: float, q_lpm: float, law: str, critical: float = 1000.0,
                  duration: float = DURATION_S) -> dict[str, Any]:
    """One cell under one law: the sustained class, the indicator's motion, lambda_1 per
    period, exponents [1/s], dominant frequency [Hz] and the seat-strike share."""
    from valve_twin.core.flow_input import constant_flow
    from valve_twin.core.model import lpm_to_si, ValveModel
    from valve_twin.core.params import ValveParams
    from valve_twin.integrate.session import simulate_rodas
    from valve_twin.studies.case_metrics import run_case
    from valve_twin.studies.indicators import analyse_run
    overrides = {'pretension': pretension, 'discharge_law': law,
                 'critical_flow_number': critical}
    case = run_case(overrides, q_lpm, duration=duration)
    model = ValveModel(ValveParams().replace(**overrides))
    flow = constant_flow(lpm_to_si(q_lpm))
    report = analyse_run(model, flow, duration)
    traj = simulate_rodas(model, flow, duration, rate_hz=SEAT_RATE_HZ, rtol=1e-9)
    minima, strikes = seat_strikes(traj.x[traj.t >= duration / 2])
    return {'pretension': pretension, 'q_lpm': q_lpm, 'discharge_law': law,
            'critical_flow_number': critical, 'class': case['class'],
            'spectral_motion': case['motion'], 'motion': report.motion,
            'lambda_1_per_cycle': report.lambda_1_per_cycle,
            'exponents': [float(v) for v in report.exponents],
            'dominant_hz': report.dominant_hz, 'amplitude': report.amplitude,
            'minima': minima, 'seat_strikes': strikes,
            'seat_strike_share': strikes / minima if minima else 0.0}


def plot(rows: list[dict[str, Any]], path: Path) -> Path:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(8, 4.2), constrained_layout=True)
    variants = sorted({(r['discharge_law'], r['critical_flow_number']) for r in rows})
    cells = sorted({(r['pretension'], r['q_lpm']) for r in rows}, key=lambda c: (c[1], c[0]))
    width = 0.8 / len(variants)
    for k, (law, crit) in enumerate(variants):
        vals = []
        for cell in cells:
            hit = [r for r in rows if (r['pretension'], r['q_lpm']) == cell
                   and (r['discharge_law'], r['critical_flow_number']) == (law, crit)]
            vals.append(hit[0]['lambda_1_per_cycle'] if hit else np.nan)
        label = law if law == 'constant' else f'tanh, lambda_crit = {crit:g}'
        ax.bar(np.arange(len(cells)) + (k - (len(variants) - 1) / 2) * width,
               np.nan_to_num(vals, nan=0.0), width, label=label)
    ax.axhline(0.02, color='k', ls='--', lw=1, label='chaos threshold 0.02')
    ax.set_xticks(range(len(cells)), [f'{f:g} N\n{q:g} L/min' for f, q in cells])
    ax.set_ylabel('lambda_1 x dominant period')
    ax.set_title('Largest Lyapunov exponent per period, by discharge law (rtol 1e-9, '
                 'second half of 0.2 s)', fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, axis='y')
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def run_study(out: Path, *, quick: bool = False, scheduler: str | None = None,
              workers: int | None = None, progress: bool = True) -> dict[str, Any]:
    """Every (cell, law) in this process; the files and the summary."""
    from tqdm import tqdm
    cells = QUICK_CELLS if quick else CELLS
    duration = QUICK_DURATION_S if quick else DURATION_S
    jobs = [(f0, q, law, crit) for f0, q in cells for law, crit in LAWS]
    if not quick:
        jobs += [(f0, q, law, crit) for f0, q in cells if q == 10.0
                 for law, crit in SENSITIVITY_LAWS]
    rows = [classify_cell(f0, q, law, crit, duration)
            for f0, q, law, crit in tqdm(jobs, desc='discharge law x cell',
                                         disable=not progress)]
    out.mkdir(parents=True, exist_ok=True)
    files = [str(plot(rows, out / 'paper_diff_discharge.png')),
             str(write_rows(rows, out / 'discharge_chaos.parquet'))]
    summary = {'study': 'discharge-chaos', 'quick': quick, 'duration_s': duration,
               'rows': rows, 'files': files + [str(out / 'summary.json')]}
    write_summary(summary, out / 'summary.json')
    return summary


if __name__ == '__main__':
    import sys
    target = Path(sys.argv[1] if len(sys.argv) > 1 else 'study_discharge-chaos')
    for r in run_study(target, quick='--quick' in sys.argv)['rows']:
        print({k: r[k] for k in ('pretension', 'q_lpm', 'discharge_law',
                                 'critical_flow_number', 'class', 'motion',
                                 'lambda_1_per_cycle', 'dominant_hz', 'seat_strike_share')})
