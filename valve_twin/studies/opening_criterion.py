"""Study `opening-criterion`: the opening delay by the paper's criterion, lift AND pressure.

Pure module. The paper's Fig. 3B-1 marks the time at which "all gradients of the
first-order system have vanished"; the opening study times the lift only. On the upper
stop the lift is pinned within a few ms, but the pressure still relaxes onto
p_e = (rho/2) (Q / A)^2, A = C_d,v S x_2 + C_d,b A_b, with the time constant of the
linearised continuity equation

    tau(Q, S) = rho beta V Q / A^2            [s]

which grows linearly with Q and as 1/S^2. This study measures, for flow steps from rest
(the paper's initial state) and several perimeters S:

- t_first_stop: the first time at the 1.7 mm stop [s];
- t_lift: the last time the lift is farther than LIFT_TOL of the stroke from its final
  value (the opening study's settling time) [s];
- t_settled: the last time the lift is outside that band OR the pressure is farther than
  PRESSURE_TOL of its final value from it (final = mean of the last 5 % of the run) [s];
  also with the tighter PRESSURE_TOL_FINE, to show how the tolerance scales it.

The paper's text (Sec. 3B) gives the shape, not numbers (its figure is not in the
source): a short, nearly constant delay from about 50-60 to 190 L/min and a delay that
grows linearly with Q above about 200 L/min. The summary scores that shape per S: the
spread of t_settled over 60-190 L/min and the straight-line fit of t_settled against Q
over 250-1000 L/min (slope, R^2), next to the slope tau predicts,
ln(1 / PRESSURE_TOL) rho beta V / A^2. Writes paper_diff_opening.png, opening_criterion.parquet
and summary.json.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from valve_twin.studies.outputs import write_rows, write_summary

FLOWS_LPM = (10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 80.0, 100.0, 150.0, 190.0, 250.0, 300.0,
             400.0, 500.0, 600.0, 700.0, 800.0, 900.0, 1000.0)
PERIMETERS_M = (0.0301, 0.04, 0.06, 0.10, 0.15, 0.2258)  # literal pi d_v ... the default
QUICK_FLOWS_LPM = (100.0, 500.0, 1000.0)
QUICK_PERIMETERS_M = (0.0301, 0.2258)
DURATION_S = 0.1            # the slowest (10-30 L/min) settle within ~60 ms
RATE_HZ = 100_000.0         # [Hz] samples: 10 us, below tau at every S < 0.1 m above 200 L/min
LIFT_TOL = 0.01             # of the stroke (as the opening study)
PRESSURE_TOL = 0.01         # of the final pressure
PRESSURE_TOL_FINE = 0.001
FLAT_RANGE_LPM = (60.0, 190.0)      # the paper's "predictable, largely constant" range
GROWTH_RANGE_LPM = (250.0, 1000.0)  # the paper's "increases linearly ... above 200 L/min"


def alpha_for(perimeter: float) -> float:
    """flow_area_factor alpha [-] that gives perimeter S [m] with the default d_v."""
    from valve_twin.core.params import ValveParams
    return perimeter / (math.pi * ValveParams().valve_diameter)


def pressure_time_constant(params, q: float) -> float:
    """tau [s] of the pressure on the upper stop at flow q [m^3/s] (constant C_d)."""
    area = params.cd_valve_max * params.perimeter * params.lift_max \
        + params.cd_bleed_max * params.bleed_area
    return params.density * params.compressibility * params.control_volume * q / area ** 2


def last_outside(t: np.ndarray, outside: np.ndarray) -> float:
    """The last sample time [s] where `outside` holds; 0 if never."""
    idx = np.flatnonzero(outside)
    return float(t[idx[-1]]) if idx.size else 0.0


def opening_times(perimeter: float, q_lpm: float, *, duration: float = DURATION_S,
                  rate_hz: float = RATE_HZ, overrides: dict | None = None) -> dict[str, Any]:
    """One flow step from rest at perimeter S [m], flow q_lpm [L/min]: the times [s] above,
    the final lift [m] and pressure [Pa], tau [s]. `settled_at_end` is False when the
    last tenth of the run still leaves a band (the times are then lower bounds)."""
    from valve_twin.core.flow_input import constant_flow
    from valve_twin.core.model import lpm_to_si, ValveModel
    from valve_twin.core.params import ValveParams
    from valve_twin.integrate.session import simulate_rodas
    params = ValveParams().replace(flow_area_factor=alpha_for(perimeter), **(overrides or {}))
    q = lpm_to_si(q_lpm)
    traj = simulate_rodas(ValveModel(params), constant_flow(q), duration, rate_hz=rate_hz)
    t, x, p = traj.t, traj.x, traj.p
    tail = slice(int(0.95 * t.size), None)
    x_f, p_f = float(x[tail].mean()), float(p[tail].mean())
    lift_out = np.abs(x - x_f) > LIFT_TOL * params.stroke
    t_lift = last_outside(t, lift_out)
    t_settled = last_outside(t, lift_out | (np.abs(p - p_f) > PRESSURE_TOL * abs(p_f)))
    t_fine = last_outside(t, lift_out | (np.abs(p - p_f) > PRESSURE_TOL_FINE * abs(p_f)))
    on_stop = x_f >= params.lift_max - LIFT_TOL * params.stroke
    return {'perimeter': float(perimeter), 'q_lpm': float(q_lpm),
            't_first_stop': traj.t_first_stop, 't_lift': t_lift, 't_settled': t_settled,
            't_settled_fine': t_fine, 'x_final': x_f, 'p_final': p_f, 'on_stop': bool(on_stop),
            'tau_s': pressure_time_constant(params, q) if on_stop else None,
            'settled_at_end': bool(t_fine < 0.9 * duration)}


def shape_scores(rows: list[dict[str, Any]], key: str = 't_settled') -> dict[str, Any]:
    """Of one perimeter's rows: the spread (max / min) of `key` over FLAT_RANGE_LPM and the
    least-squares line of `key` [s] against Q [L/min] over GROWTH_RANGE_LPM (slope [s per
    L/min], R^2), and the ratio of its value at the highest flow to that at 190 L/min."""
    def pick(lo, hi):
        sel = [r for r in rows if lo <= r['q_lpm'] <= hi and r[key] > 0]
        return np.array([r['q_lpm'] for r in sel]), np.array([r[key] for r in sel])
    q_flat, t_flat = pick(*FLAT_RANGE_LPM)
    q_grow, t_grow = pick(*GROWTH_RANGE_LPM)
    out: dict[str, Any] = {'flat_spread': float(t_flat.max() / t_flat.min())
                           if t_flat.size else None}
    if q_grow.size >= 3:
        slope, icpt = np.polyfit(q_grow, t_grow, 1)
        resid = t_grow - (slope * q_grow + icpt)
        ss = float(((t_grow - t_grow.mean()) ** 2).sum())
        out.update(slope_s_per_lpm=float(slope),
                   r2=1.0 - float((resid ** 2).sum()) / ss if ss > 0 else None)
    else:
        out.update(slope_s_per_lpm=None, r2=None)
    ref = [r[key] for r in rows if r['q_lpm'] == FLAT_RANGE_LPM[1]]
    top = max(rows, key=lambda r: r['q_lpm'])
    out['ratio_top_to_190'] = float(top[key] / ref[0]) if ref and ref[0] > 0 else None
    return out


def predicted_slope(perimeter: float, tol: float = PRESSURE_TOL) -> float:
    """d t_settled / d Q [s per L/min] if the delay on the stop were tau ln(1 / tol)."""
    from valve_twin.core.model import lpm_to_si
    from valve_twin.core.params import ValveParams
    params = ValveParams().replace(flow_area_factor=alpha_for(perimeter))
    return math.log(1.0 / tol) * pressure_time_constant(params, lpm_to_si(1.0))


def plot(rows: list[dict[str, Any]], perimeters, path: Path) -> Path:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(8, 4.8), constrained_layout=True)
    for i, s in enumerate(perimeters):
        sel = sorted((r for r in rows if r['perimeter'] == s), key=lambda r: r['q_lpm'])
        q = [r['q_lpm'] for r in sel]
        ax.semilogy(q, [r['t_settled'] * 1e3 for r in sel], 'o-', ms=3, color=f'C{i}',
                    label=f'S = {s:.3f} m: lift and pressure settled')
        ax.semilogy(q, [r['t_lift'] * 1e3 for r in sel], ':', color=f'C{i}', lw=1)
    ax.axvspan(*FLAT_RANGE_LPM, color='0.9', zorder=0)
    ax.set_xlabel('flow step Q [L/min]')
    ax.set_ylabel('delay after the step [ms]')
    ax.set_title("Opening delay, the paper's criterion (solid: lift within 1 % of the stroke "
                 "and p within 1 %;\ndotted: lift only; grey: the paper's constant-delay range)",
                 fontsize=9)
    ax.grid(alpha=0.3, which='both')
    ax.legend(fontsize=7)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def run_study(out: Path, *, quick: bool = False, scheduler: str | None = None,
              workers: int | None = None, progress: bool = True) -> dict[str, Any]:
    """All (S, Q) runs in this process; the files and the summary."""
    from tqdm import tqdm
    perimeters = QUICK_PERIMETERS_M if quick else PERIMETERS_M
    flows = QUICK_FLOWS_LPM if quick else FLOWS_LPM
    duration = 0.02 if quick else DURATION_S
    pairs = [(s, q) for s in perimeters for q in flows]
    rows = [opening_times(s, q, duration=duration)
            for s, q in tqdm(pairs, desc='opening delay (S, Q)', disable=not progress)]
    scores = []
    for s in perimeters:
        sel = [r for r in rows if r['perimeter'] == s]
        scores.append({'perimeter': s, 'lift_only': shape_scores(sel, 't_lift'),
                       'lift_and_pressure': shape_scores(sel, 't_settled'),
                       'lift_and_pressure_fine': shape_scores(sel, 't_settled_fine'),
                       'predicted_slope_s_per_lpm': predicted_slope(s)})
    out.mkdir(parents=True, exist_ok=True)
    files = [str(plot(rows, perimeters, out / 'paper_diff_opening.png')),
             str(write_rows(rows, out / 'opening_criterion.parquet'))]
    summary = {'study': 'opening-criterion', 'quick': quick, 'duration_s': duration,
               'tolerances': {'lift_of_stroke': LIFT_TOL, 'pressure_of_final': PRESSURE_TOL,
                              'pressure_of_final_fine': PRESSURE_TOL_FINE},
               'rows': rows, 'scores': scores,
               'files': files + [str(out / 'summary.json')]}
    write_summary(summary, out / 'summary.json')
    return summary


if __name__ == '__main__':
    import sys
    target = Path(sys.argv[1] if len(sys.argv) > 1 else 'study_opening-criterion')
    result = run_study(target, quick='--quick' in sys.argv)
    for sc in result['scores']:
        print(sc)
