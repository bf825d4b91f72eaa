"""Physics the paper leaves out, each switched on alone, measured on both stability tables.

The twin's model follows the paper's equations (docs/model.md). Three effects it omits
could matter for the tables, and each is tried here as an option of the continuity
equation p' = (Q - Q_v - Q_b) / (beta V):

- `displacement_flow`: the volume the moving poppet sweeps, A_p v, leaves the upstream
  chamber: p' = (Q - Q_v - Q_b - A_p v) / (beta V). In the chaotic cells A_p v peaks at
  about a quarter of Q;
- `bulk_modulus`: the oil's tangent bulk modulus rising with pressure, K(p) = K_0 + K_1 p
  (K_0 = 1 / compressibility, K_1 = BULK_SLOPE, a mineral oil's), so p' is scaled by
  K(p) / K_0;
- `cavitation`: the upstream pressure cannot fall below the vapour pressure (gauge
  CAVITATION_GAUGE_PA, absolute zero): p' is held at >= 0 there.

The compiled integrator implements the paper's model only (its contact-phase closed form
and step bounds use the Jacobian's structure, with dp'/dv = 0), so these runs use scipy's
Radau (rtol 1e-6, the integrator's absolute tolerances) on the same right-hand side with
the option added (numba-compiled here from the model's kernels), and the tables' class
criterion (`case_metrics.classify_run`) on the 20 kHz samples. The same scipy run without
any option is the reference each option is compared with, and its classes are checked
against the compiled integrator's (`case_metrics.run_case`): they agree cell by cell.

    valve-twin study physics-options --out DIR [--quick]
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numba
import numpy as np
from scipy.integrate import solve_ivp

import valve_twin._numba_cache  # noqa: F401  (the cache folder, before numba compiles)
from valve_twin.core import kernels as kn
from valve_twin.core.model import lpm_to_si, ValveModel
from valve_twin.core.params import ValveParams
from valve_twin.integrate.session import default_atol
from valve_twin.studies.case_metrics import classify_run, RATE_HZ, run_case
from valve_twin.studies.cases import stability_table_cells
from valve_twin.studies.defaults import DEFAULT_DURATION, DEFAULT_RTOL
from valve_twin.studies.outputs import write_summary

OPTIONS = ('displacement_flow', 'bulk_modulus', 'cavitation')
BULK_SLOPE = 10.0                 #: K_1 [-]: dK/dp of a mineral oil (about 8-12)
CAVITATION_GAUGE_PA = -1.0e5      #: [Pa] gauge vapour pressure (absolute zero at 1 bar)
QUICK_CELLS = ('T1_m0.0205_Q100', 'T2_F030_Q10', 'T2_F030_Q100', 'T1_m0.0005_Q100')


@numba.njit(cache=True)
def _rhs(t, y, q, pv, flags):
    """f(y) [m/s, m/s², Pa/s]; flags: (1: displacement flow, K_1 C_0 [1/Pa] of the bulk
    modulus (0: constant), 1: cavitation floor)."""
    dx, dv, dp = kn.derivatives(y[0], y[1], y[2], q, pv)
    dp -= flags[0] * pv[kn.P_AP] * y[1] * pv[kn.P_INV_BETA_V]
    dp *= 1.0 + flags[1] * y[2]                     # K(p) / K_0 = 1 + K_1 C_0 p
    if flags[2] > 0.0 and y[2] <= CAVITATION_GAUGE_PA and dp < 0.0:
        dp = 0.0
    out = np.empty(3)
    out[0], out[1], out[2] = dx, dv, dp
    return out


@numba.njit(cache=True)
def _jac(t, y, q, pv, flags):
    """df/dy of `_rhs` (the bulk modulus's own p-derivative and the floor left out:
    Radau's Newton iteration needs a good Jacobian, not an exact one)."""
    j10, j11, j12, j20, j22 = kn.jacobian_entries(y[0], y[1], y[2], pv)
    scale = 1.0 + flags[1] * y[2]
    jac = np.zeros((3, 3))
    jac[0, 1] = 1.0
    jac[1, 0], jac[1, 1], jac[1, 2] = j10, j11, j12
    jac[2, 0], jac[2, 2] = j20 * scale, j22 * scale
    jac[2, 1] = -flags[0] * pv[kn.P_AP] * pv[kn.P_INV_BETA_V] * scale
    return jac


def flags_for(option: str | None, params: ValveParams) -> np.ndarray:
    """The flags of `_rhs` for one option (None: the paper's model)."""
    if option is not None and option not in OPTIONS:
        raise ValueError(f'option {option!r}: one of {", ".join(OPTIONS)}')
    return np.array([1.0 if option == 'displacement_flow' else 0.0,
                     BULK_SLOPE * params.compressibility if option == 'bulk_modulus' else 0.0,
                     1.0 if option == 'cavitation' else 0.0])


def run_cell(overrides: dict[str, float], q_lpm: float, option: str | None,
             duration: float = DEFAULT_DURATION) -> dict[str, Any]:
    """One cell from rest with scipy Radau: its class, lift range over the last quarter
    (of the stroke), lowest pressure [Pa], the largest displacement flow over Q [-]."""
    params = ValveParams().replace(**overrides)
    model = ValveModel(params)
    q = lpm_to_si(q_lpm)
    t_eval = np.arange(int(round(duration * RATE_HZ)) + 1) / RATE_HZ
    wall0 = time.perf_counter()
    sol = solve_ivp(_rhs, (0.0, duration), np.zeros(3), method='Radau', jac=_jac,
                    args=(q, model.pv, flags_for(option, params)), t_eval=t_eval,
                    rtol=DEFAULT_RTOL, atol=default_atol(DEFAULT_RTOL))
    if sol.status != 0:
        raise RuntimeError(f'{overrides} Q = {q_lpm:g} L/min, {option}: {sol.message}')
    x, v, p = sol.y
    t = sol.t
    last = t >= 0.75 * duration
    return {'overrides': dict(overrides), 'q_lpm': q_lpm, 'option': option or 'none',
            'class': classify_run(t, x, duration, params.stroke, params.lift_max),
            'amplitude': float(np.ptp(x[last]) / params.stroke),
            'p_min': float(p.min()),
            'displacement_over_q': float(np.max(np.abs(params.pressure_area * v)) / q),
            'wall_s': time.perf_counter() - wall0, 'rhs_evaluations': int(sol.nfev)}


def _agrees(cls: str, paper: str) -> bool:
    return (cls == 'unstable') == (paper == 'unstable')


def run_study(out: Path, *, quick: bool = False, scheduler: str | None = None,
              workers: int | None = None, progress: bool = True) -> dict[str, Any]:
    """Every table cell with the paper's model and with each option (scipy Radau), the
    compiled integrator's classes beside them; the files and the summary."""
    from tqdm import tqdm
    cells = stability_table_cells()
    if quick:
        cells = [c for c in cells if c.name in QUICK_CELLS]
    rows = []
    jobs = [(c, o) for c in cells for o in (None, *OPTIONS)]
    for cell, option in tqdm(jobs, desc='cells x options (scipy Radau)', disable=not progress):
        row = run_cell(cell.overrides, cell.q_lpm, option)
        row.update(cell=cell.name, table=cell.table, paper=cell.paper_class)
        rows.append(row)
    compiled = {c.name: run_case(c.overrides, c.q_lpm)['class'] for c in cells}
    by = {(r['cell'], r['option']): r for r in rows}
    summary_rows = []
    for option in ('none', *OPTIONS):
        for table in (1, 2):
            mine = [r for r in rows if r['option'] == option and r['table'] == table]
            changed = [r['cell'] for r in mine
                       if (r['class'] == 'unstable') != (by[(r['cell'], 'none')]['class'] ==
                                                        'unstable')]
            summary_rows.append({'option': option, 'table': table, 'cells': len(mine),
                                 'agree_with_paper': sum(_agrees(r['class'], r['paper'])
                                                         for r in mine),
                                 'changed_vs_paper_model': changed})
    reference = [{'cell': c.name, 'compiled': compiled[c.name],
                  'scipy': by[(c.name, 'none')]['class']} for c in cells]
    out.mkdir(parents=True, exist_ok=True)
    summary = {'study': 'physics-options', 'quick': quick, 'duration_s': DEFAULT_DURATION,
               'bulk_slope': BULK_SLOPE, 'cavitation_gauge_pa': CAVITATION_GAUGE_PA,
               'tables': summary_rows, 'reference_agrees': sum(
                   (r['compiled'] == 'unstable') == (r['scipy'] == 'unstable')
                   for r in reference), 'reference': reference, 'rows': rows,
               'files': [str(out / 'summary.json')]}
    write_summary(summary, out / 'summary.json')
    return summary


if __name__ == '__main__':
    import sys
    result = run_study(Path(sys.argv[1] if len(sys.argv) > 1 else 'study_physics-options'),
                       quick='--quick' in sys.argv)
    for line in result['tables']:
        print(line)
    print('compiled vs scipy (paper model):', result['reference_agrees'], 'of',
          len(result['reference']))
