"""Study `bifurcation`: the Hopf curve flow x parameter drawn over a simulated stability map.

Pure module. Over a grid of flows (geometric, L/min) x one second parameter (pretension,
mass or damping; studies.defaults.BIFURCATION_AXES):

- the Hopf curve: `analysis.bifurcation.hopf_curve` at each of the map's parameter values,
  and the flows where the equilibrium lifts off the seat and reaches the upper stop
  (`regime_changes`, on up to REGIME_VALUES of them, interpolated between);
- the map: every cell a run from rest (sweep_engine, on dask, cached per cell) classed by
  case_metrics as the stability maps are: `unstable` (a sustained oscillation) counts as
  oscillating, `stable` and `transient_chatter` (decaying) as settled;
- the comparison: each cell's side is the linear stability of its equilibrium (the
  eigenvalues the sweep computes at every cell; between the stops their boundary is the
  Hopf curve, at the seat the lift-off, where the Jacobian jumps). The agreement is the
  share of stable-side cells that settle and of unstable-side cells that oscillate; each
  disagreement gets a reason (near the Hopf curve or the lift-off: within NEAR_STEPS flow
  steps; a chatter below the classifier's amplitude threshold; a sustained oscillation
  beside a stable equilibrium: bistable).

Writes bifurcation.png, cells.parquet (one row per cell), hopf_curve.parquet (one row per
Hopf point), regime_changes.parquet and summary.json.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from valve_twin.studies.case_metrics import DEFAULT_DURATION, DEFAULT_RTOL, SUSTAINED_AMPLITUDE
from valve_twin.studies.defaults import (BIFURCATION_AXES, BIFURCATION_FLOWS_LPM,
                                         BIFURCATION_QUICK_SIZE, BIFURCATION_SIZE)
from valve_twin.studies.outputs import write_rows, write_summary
from valve_twin.studies.sweep_engine import run_sweep
from valve_twin.studies.sweep_spec import Case

QUICK_DURATION = 0.1        # [s] the reduced form's runs (the slowest decay seen: 0.05 s)
CURVE_FLOWS = 61            # bracketing grid of each Hopf search (Brent refines to 1e-12)
REGIME_VALUES = 25          # parameter values at which lift-off and upper stop are located
QUICK_CURVE_FLOWS = 31      # the reduced form's (one crossing per value: still bracketed)
QUICK_REGIME_VALUES = 10     # every value of the reduced map (lift-off between them: no gap)
NEAR_STEPS = 1.0            # a cell this many flow-grid steps from a boundary is `near` it
QUIET_AMPLITUDE = 1e-4      # of the stroke: a settled run's last-quarter peak-to-peak
"""Below it a run counts as at rest; a `stable` run between it and the classifier's
SUSTAINED_AMPLITUDE (1 % of the stroke) still oscillates, too little to count."""


def axis(lo: float, hi: float, n: int, spacing: str) -> list[float]:
    """n values from lo to hi, geometric or linear (one value: lo)."""
    if n == 1:
        return [float(lo)]
    grid = np.geomspace(lo, hi, n) if spacing == 'geometric' else np.linspace(lo, hi, n)
    return [float(v) for v in grid]


def flow_axis(lo: float, hi: float, n: int) -> tuple[list[float], str]:
    """The map's flows [L/min]: geometric when lo > 0, else linear."""
    spacing = 'geometric' if lo > 0.0 else 'linear'
    return axis(lo, hi, n, spacing), spacing


def _coordinate(values: Any, spacing: str) -> np.ndarray:
    values = np.asarray(values, dtype=float)
    return np.log(values) if spacing == 'geometric' else values


def _steps(q: float, q_ref: float | None, step: float, spacing: str) -> float:
    """|q - q_ref| in flow-grid steps (inf where there is no q_ref)."""
    if q_ref is None or not math.isfinite(q_ref) or (spacing == 'geometric' and q_ref <= 0):
        return math.inf
    a, b = _coordinate([q, q_ref], spacing)
    return float(abs(a - b) / step) if step > 0 else math.inf


def boundaries(base: dict[str, float], name: str, values: list[float], q_lo: float,
               q_hi: float, n_regime: int, n_flows: int) -> dict[str, Any]:
    """The Hopf curve at every value and the regime changes at up to n_regime of them."""
    from valve_twin.analysis.bifurcation import hopf_curve, regime_changes
    from valve_twin.core.model import lpm_to_si
    from valve_twin.core.params import ValveParams
    params = ValveParams().replace(**base)
    lo, hi = lpm_to_si(q_lo), lpm_to_si(q_hi)
    curve = hopf_curve(params, name, values, lo, hi, n_flows=n_flows)
    picks = sorted({int(round(i)) for i in np.linspace(0, len(values) - 1,
                                                        min(n_regime, len(values)))})
    regimes = []
    for i in picks:
        for c in regime_changes(params.replace(**{name: values[i]}), lo, hi, n_flows=n_flows):
            regimes.append({name: values[i], 'q_lpm': c.q_lpm, 'before': c.before,
                            'after': c.after, 'growth_before': c.growth_before,
                            'growth_after': c.growth_after})
    hopf = [{**r, 'value_index': j} for j, v in enumerate(values)
            for r in curve.rows() if r[name] == v]
    return {'hopf': hopf, 'regimes': regimes, 'regime_values': [values[i] for i in picks]}


def _regime_line(regimes: list[dict[str, Any]], name: str, before: str, after: str,
                 values: list[float], spacing: str) -> list[float | None]:
    """The flow [L/min] of one regime change at each value, interpolated (in the axis'
    coordinate) between the values where it was located; None outside them."""
    pts = sorted((r[name], r['q_lpm']) for r in regimes
                 if r['before'] == before and r['after'] == after)
    if not pts:
        return [None] * len(values)
    xs = _coordinate([p[0] for p in pts], spacing)
    qs = np.log([p[1] for p in pts])
    out = []
    for v in values:
        c = float(_coordinate([v], spacing)[0])
        inside = xs[0] - 1e-12 <= c <= xs[-1] + 1e-12
        out.append(float(np.exp(np.interp(c, xs, qs))) if inside else None)
    return out


def classify(rows: list[dict[str, Any]], name: str, values: list[float], flows: list[float],
             flow_spacing: str, found: dict[str, Any],
             param_spacing: str) -> list[dict[str, Any]]:
    """One dict per cell (values outer, flows inner, as the cases): the simulated class,
    the side of the equilibrium, the distances to the boundaries, agreement and reason."""
    step = (float(np.diff(_coordinate(flows, flow_spacing)).mean()) if len(flows) > 1
            else math.inf)
    hopf_at: dict[int, list[float]] = {}
    for r in found['hopf']:
        hopf_at.setdefault(r['value_index'], []).append(r['q_lpm'])
    lift_off = _regime_line(found['regimes'], name, 'seat', 'open', values, param_spacing)
    cells = []
    for k, row in enumerate(rows):
        j, i = divmod(k, len(flows))
        q = flows[i]
        ok = row.get('status') == 'ok'
        detail = row.get('class', 'error') if ok else 'error'
        simulated = {'unstable': 'oscillating', 'error': 'error'}.get(detail, 'settled')
        eq = row.get('equilibrium') or {}
        side = ('unknown' if eq.get('stable') is None
                else 'stable' if eq['stable'] else 'unstable')
        d_hopf = min((_steps(q, qh, step, flow_spacing) for qh in hopf_at.get(j, [])),
                     default=math.inf)
        d_lift = _steps(q, lift_off[j], step, flow_spacing)
        compared = simulated != 'error' and side != 'unknown'
        agrees = compared and ((side == 'stable') == (simulated == 'settled'))
        reason = None
        if compared and not agrees:
            amplitude = row.get('amplitude') or 0.0
            if d_hopf <= NEAR_STEPS:
                reason = 'near_hopf'
            elif d_lift <= NEAR_STEPS:
                reason = 'near_lift_off'
            elif side == 'unstable' and QUIET_AMPLITUDE < amplitude <= SUSTAINED_AMPLITUDE:
                reason = 'below_threshold'
            elif side == 'stable':
                reason = 'bistable'
            else:
                reason = 'other'
        cells.append({name: values[j], 'q_lpm': q, 'class': simulated, 'class_detail': detail,
                      'motion': row.get('motion'), 'amplitude': row.get('amplitude'),
                      'dominant_hz': row.get('dominant_hz'), 'side': side,
                      'equilibrium_x': eq.get('x'), 'on_stop': eq.get('on_stop'),
                      'max_real_eigenvalue': eq.get('max_real_eigenvalue'),
                      'hopf_steps': d_hopf, 'lift_off_steps': d_lift,
                      'near': min(d_hopf, d_lift) <= NEAR_STEPS, 'compared': compared,
                      'agrees': agrees, 'reason': reason, 'error': row.get('error')})
    return cells


def _share(cells: list[dict[str, Any]]) -> dict[str, Any]:
    stable = [c for c in cells if c['side'] == 'stable']
    unstable = [c for c in cells if c['side'] == 'unstable']
    settled = sum(c['class'] == 'settled' for c in stable)
    oscillating = sum(c['class'] == 'oscillating' for c in unstable)
    moving = sum(c['class'] == 'oscillating' or (c['amplitude'] or 0.0) > QUIET_AMPLITUDE
                 for c in unstable)
    n = len(stable) + len(unstable)
    return {'cells': n, 'stable_side': len(stable), 'stable_side_settled': settled,
            'unstable_side': len(unstable), 'unstable_side_oscillating': oscillating,
            'unstable_side_moving': moving,
            'stable_share': settled / len(stable) if stable else None,
            'unstable_share': oscillating / len(unstable) if unstable else None,
            'unstable_share_moving': moving / len(unstable) if unstable else None,
            'share': (settled + oscillating) / n if n else None}


def agreement(cells: list[dict[str, Any]]) -> dict[str, Any]:
    """The shares over every compared cell and over those away from the boundaries, and
    the disagreements counted by reason."""
    compared = [c for c in cells if c['compared']]
    reasons: dict[str, int] = {}
    for c in compared:
        if not c['agrees']:
            reasons[c['reason']] = reasons.get(c['reason'], 0) + 1
    return {'all': _share(compared), 'away': _share([c for c in compared if not c['near']]),
            'near': _share([c for c in compared if c['near']]),
            'near_hopf': _share([c for c in compared if c['hopf_steps'] <= NEAR_STEPS]),
            'near_lift_off': _share([c for c in compared
                                     if c['lift_off_steps'] <= NEAR_STEPS]),
            'disagreements': sum(not c['agrees'] for c in compared), 'by_reason': reasons,
            'not_compared': len(cells) - len(compared), 'near_steps': NEAR_STEPS}


def _edges(values: list[float], spacing: str) -> np.ndarray:
    c = _coordinate(values, spacing)
    if c.size == 1:
        c = np.array([c[0] - 0.5, c[0] + 0.5])
        mids = c
    else:
        mids = np.concatenate([[c[0] - (c[1] - c[0]) / 2], (c[1:] + c[:-1]) / 2,
                               [c[-1] + (c[-1] - c[-2]) / 2]])
    return np.exp(mids) if spacing == 'geometric' else mids


def plot(cells: list[dict[str, Any]], found: dict[str, Any], name: str, label: str,
         values: list[float], flows: list[float], flow_spacing: str, param_spacing: str,
         share: dict[str, Any], path: Path) -> Path:
    """The simulated classes as colour, the Hopf curve, lift-off and upper stop as lines,
    the cells that disagree with the equilibrium's stability crossed."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    colours = {'stable': 0, 'transient_chatter': 1, 'unstable': 2, 'error': 3}
    cmap = matplotlib.colors.ListedColormap(['#7fbf7f', '#f2c46d', '#e07060', '#999999'])
    grid = np.array([colours.get(c['class_detail'], 3) for c in cells]).reshape(
        len(values), len(flows))
    fig, ax = plt.subplots(figsize=(9, 6.2), constrained_layout=True)
    ax.pcolormesh(_edges(flows, flow_spacing), _edges(values, param_spacing), grid,
                  cmap=cmap, vmin=-0.5, vmax=3.5, shading='flat')
    handles = [matplotlib.patches.Patch(color=cmap(v), label=f'run from rest: '
                                        f'{k.replace("_", " ")}')
               for k, v in colours.items() if (grid == v).any()]
    by_index: dict[int, list[tuple[float, float]]] = {}
    for r in found['hopf']:
        by_index.setdefault(r['value_index'], []).append((r['q_lpm'], r[name]))
    branches: dict[int, list[tuple[float, float]]] = {}
    for j in sorted(by_index):
        for k, pt in enumerate(sorted(by_index[j])):
            branches.setdefault(k, []).append(pt)
    for k, pts in branches.items():
        q, v = zip(*pts, strict=True)
        (h,) = ax.plot(q, v, 'k-', lw=2.0, marker='.', ms=3)
        if k == 0:
            h.set_label('Hopf curve (eigenvalues)')
            handles.append(h)
    for (before, after, style, text) in (('seat', 'open', '--', 'lift-off'),
                                         ('open', 'upper', ':', 'upper stop reached')):
        pts = sorted((r[name], r['q_lpm']) for r in found['regimes']
                     if r['before'] == before and r['after'] == after)
        if pts:
            (h,) = ax.plot([p[1] for p in pts], [p[0] for p in pts], 'k', ls=style, lw=1.3,
                           label=text)
            handles.append(h)
    off = [(c['q_lpm'], c[name]) for c in cells if c['compared'] and not c['agrees']]
    if off:
        h = ax.scatter(*zip(*off, strict=True), marker='x', s=14, c='k', lw=0.8,
                       label="disagrees with the equilibrium's stability")
        handles.append(h)
    if flow_spacing == 'geometric':
        ax.set_xscale('log')
    if param_spacing == 'geometric':
        ax.set_yscale('log')
    ax.set_xlim(_edges(flows, flow_spacing)[[0, -1]])
    ax.set_ylim(_edges(values, param_spacing)[[0, -1]])
    ax.set_xlabel('flow Q [L/min]')
    ax.set_ylabel(label)

    def pct(x):
        return 'n/a' if x is None else f'{100 * x:.1f} %'
    every, hopf = share['all'], share['near_hopf']
    ax.set_title(f'{len(flows)} flows x {len(values)} values, runs from rest against the '
                 "equilibrium's eigenvalues: stable side settled "
                 f'{pct(every["stable_share"])}, unstable side oscillating '
                 f'{pct(every["unstable_share"])}\n(moving at all, peak-to-peak above '
                 f'{100 * QUIET_AMPLITUDE:g} % of the stroke: '
                 f'{pct(every["unstable_share_moving"])}); within '
                 f'{NEAR_STEPS:g} flow step of the Hopf curve '
                 f'{hopf["stable_side_settled"] + hopf["unstable_side_oscillating"]} of '
                 f'{hopf["cells"]} cells agree', fontsize=8.5)
    ax.legend(handles=handles, loc='upper left', fontsize=7, framealpha=0.85)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


LABELS = {'pretension': 'pretension F0 [N]', 'mass': 'mass m [kg]',
          'damping': 'damping c [N s/m]'}


def run_study(out: Path, *, quick: bool = False, scheduler: str | None = None,
              workers: int | None = None, progress: bool = True, param: str = 'pretension',
              param_range: tuple[float, float] | None = None,
              q_range: tuple[float, float] | None = None,
              size: tuple[int, int] | None = None) -> dict[str, Any]:
    """Compute the curve and the map, compare, write the files; the summary."""
    default_range, param_spacing, base = BIFURCATION_AXES[param]
    lo, hi = param_range if param_range is not None else default_range
    q_lo, q_hi = q_range if q_range is not None else BIFURCATION_FLOWS_LPM
    n_q, n_p = size if size is not None else (BIFURCATION_QUICK_SIZE if quick
                                              else BIFURCATION_SIZE)
    duration = QUICK_DURATION if quick else DEFAULT_DURATION
    values = axis(lo, hi, n_p, param_spacing)
    flows, flow_spacing = flow_axis(q_lo, q_hi, n_q)
    cases = [Case({**base, param: v}, q, duration, DEFAULT_RTOL) for v in values for q in flows]
    result = run_sweep(cases, out / 'cache', scheduler=scheduler, workers=workers,
                       progress=progress)
    t0 = time.perf_counter()
    found = boundaries(base, param, values, q_lo, q_hi,
                       QUICK_REGIME_VALUES if quick else REGIME_VALUES,
                       QUICK_CURVE_FLOWS if quick else CURVE_FLOWS)
    curve_s = time.perf_counter() - t0
    cells = classify(result.rows, param, values, flows, flow_spacing, found, param_spacing)
    share = agreement(cells)
    label = LABELS.get(param, param)
    files = [str(plot(cells, found, param, label, values, flows, flow_spacing, param_spacing,
                      share, out / 'bifurcation.png')),
             str(write_rows(cells, out / 'cells.parquet')),
             str(write_rows(found['hopf'] or [{param: None, 'q_lpm': None}],
                            out / 'hopf_curve.parquet')),
             str(write_rows(found['regimes'] or [{param: None, 'q_lpm': None}],
                            out / 'regime_changes.parquet'))]
    summary = {
        'study': 'bifurcation', 'quick': quick, 'parameter': param, 'base': base,
        'range': [lo, hi], 'spacing': param_spacing, 'values': values,
        'flows_lpm': flows, 'flow_spacing': flow_spacing, 'size': [n_q, n_p],
        'duration_s': duration, 'agreement': share, 'hopf_curve': found['hopf'],
        'regime_changes': found['regimes'],
        'disagreements': [{k: c[k] for k in (param, 'q_lpm', 'side', 'class_detail',
                                             'amplitude', 'hopf_steps', 'lift_off_steps',
                                             'reason')}
                          for c in cells if c['compared'] and not c['agrees']],
        'cells_total': len(cells), 'wall_s': result.wall_s, 'curve_s': curve_s,
        'workers': result.workers, 'computed': result.computed, 'cached': result.cached,
        'failed': result.failed}
    files.append(str(out / 'summary.json'))
    summary['files'] = files
    write_summary(summary, out / 'summary.json')
    return summary
