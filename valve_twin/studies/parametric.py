"""Parametric studies (the paper's Figs. 3C-1 to 3C-14): one model parameter varied.

Pure module. For a study (bleed, mass, pretension, stiffness, damping, compressibility):

- orbits.png: the trajectories in (x, v, p) at 10, 50, 100 and 500 L/min, one per value;
- timeseries.png and spectra.png: the lift x(t) and its Welch spectrum (second half);
- map.png: the displacement map over value x time x flow (0-100 L/min): per value, the
  largest lift in each millisecond against time and flow, as the paper's Figs. 3C-4/7/10/13;
- cases.parquet and summary.json: every run's figures (case_metrics) and class;
- optionally (rrd) the lift series as a Rerun recording, one panel per flow.

The runs go through the sweep engine (dask, cached per case). The values: the paper's
tables for mass and pretension; elsewhere the paper gives only ranges in its text, so the
values are chosen to span them (each choice is stated in VALUES' comments).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from valve_twin.studies.cases import FLOWS_LPM, TABLE1_MASSES_KG, TABLE2_PRETENSIONS_N
from valve_twin.studies.case_metrics import DEFAULT_DURATION, DEFAULT_RTOL
from valve_twin.studies.outputs import write_rows, write_summary
from valve_twin.studies.sweep_engine import run_sweep
from valve_twin.studies.sweep_spec import Case


@dataclasses.dataclass(frozen=True)
class Parametric:
    """One study: the parameter, its values (SI), and how the figures label them."""

    parameter: str
    values: tuple[float, ...]
    label: str             #: with the unit of the plotted value
    scale: float           #: SI value times scale = plotted value


STUDIES = {
    # Sec. 3C-1: "0/15/29 clicks" of a bleed adjuster; 2.7 mm^2 is the baseline (App. A)
    'bleed': Parametric('bleed_area', (0.0, 1.4e-6, 2.7e-6), 'A_b [mm^2]', 1e6),
    'mass': Parametric('mass', TABLE1_MASSES_KG, 'm [kg]', 1.0),             # Tab. 1
    'pretension': Parametric('pretension', TABLE2_PRETENSIONS_N, 'F0 [N]', 1.0),  # Tab. 2
    # Sec. 3C-4 names overshoot "at around 5100 to 7600 N/m": the baseline up past that
    'stiffness': Parametric('spring_stiffness', (200.0, 2600.0, 5100.0, 7600.0, 10100.0),
                            'k [N/m]', 1.0),
    # Sec. 3C-5: chatter "significant at c < 100, vanishes at c > 200 N s/m"
    'damping': Parametric('damping', (1.0, 10.0, 50.0, 100.0, 200.0, 400.0), 'c [N s/m]', 1.0),
    # Sec. 3C-6 gives no values: the baseline and 10x, 100x (air in the oil)
    'compressibility': Parametric('compressibility', (7.6e-10, 7.6e-9, 7.6e-8),
                                  'beta [1/GPa]', 1e9),
}
MAP_FLOWS_LPM = tuple(float(q) for q in range(5, 101, 5))
MAP_RATE_HZ = 1000.0
QUICK_DURATION = 0.02


def _cases(study: Parametric, flows, duration: float, trace_hz: float) -> list[Case]:
    return [Case({study.parameter: v}, float(q), duration, DEFAULT_RTOL, trace_hz)
            for v in study.values for q in flows]


def _trajectories(study: Parametric, duration: float, progress: bool) -> dict:
    """{(value, q): Trajectory} at the four flows (kept in memory for the figures)."""
    from tqdm import tqdm
    from valve_twin.core.flow_input import constant_flow
    from valve_twin.core.model import lpm_to_si, ValveModel
    from valve_twin.core.params import ValveParams
    from valve_twin.integrate.session import simulate_rodas
    out = {}
    pairs = [(v, q) for v in study.values for q in FLOWS_LPM]
    for v, q in tqdm(pairs, desc='trajectories', disable=not progress):
        model = ValveModel(ValveParams().replace(**{study.parameter: v}))
        out[v, q] = simulate_rodas(model, constant_flow(lpm_to_si(q)), duration)
    return out


def _figure(nrows: int = 2, ncols: int = 2, **kw):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt, *plt.subplots(nrows, ncols, constrained_layout=True, **kw)


def plot_orbits(study: Parametric, trajs: dict, path: Path) -> Path:
    plt, fig, _ = _figure(figsize=(11, 9), subplot_kw={'projection': '3d'})
    for ax, q in zip(fig.axes, FLOWS_LPM, strict=True):
        for v in study.values:
            tr = trajs[v, q]
            ax.plot(tr.x * 1e3, tr.v, tr.p * 1e-6, lw=0.7,
                    label=f'{study.label.split()[0]} = {v * study.scale:g}')
        ax.set_xlabel('x [mm]')
        ax.set_ylabel('v [m/s]')
        ax.set_zlabel('p [MPa]')
        ax.set_title(f'Q = {q:g} L/min')
    fig.axes[0].legend(fontsize=7)
    fig.suptitle(f'Orbits in phase space, {study.label} varied')
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _plot_per_flow(study: Parametric, trajs: dict, path: Path, curve, *, xlabel: str,
                   ylabel: str, log_y: bool = False, xlim=None) -> Path:
    """One panel per flow, one curve per value: curve(trajectory) -> (abscissa, ordinate)."""
    plt, fig, axes = _figure(figsize=(11, 7), sharex=True)
    for ax, q in zip(axes.flat, FLOWS_LPM, strict=True):
        for v in study.values:
            a, b = curve(trajs[v, q])
            (ax.semilogy if log_y else ax.plot)(a, b, lw=0.7, label=f'{v * study.scale:g}')
        if xlim is not None:
            ax.set_xlim(*xlim)
        ax.set_title(f'Q = {q:g} L/min')
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel(xlabel)
    axes.flat[0].legend(title=study.label, fontsize=7)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_timeseries(study: Parametric, trajs: dict, path: Path) -> Path:
    return _plot_per_flow(study, trajs, path, lambda tr: (tr.t * 1e3, tr.x * 1e3),
                          xlabel='t [ms]', ylabel='x [mm]')


def plot_spectra(study: Parametric, trajs: dict, path: Path) -> Path:
    from valve_twin.chaos.spectra import welch_psd

    def spectrum(tr):
        half = tr.t >= tr.t[-1] / 2
        f, psd = welch_psd(tr.x[half] * 1e3, 1.0 / (tr.t[1] - tr.t[0]))
        return f, np.maximum(psd, 1e-30)
    return _plot_per_flow(study, trajs, path, spectrum, xlabel='f [Hz]',
                          ylabel='PSD of x [mm^2/Hz]', log_y=True, xlim=(0, 8000))


def plot_map(study: Parametric, rows: list[dict[str, Any]], path: Path,
             duration: float) -> Path:
    n = len(study.values)
    plt, fig, axes = _figure(1, n, figsize=(3.2 * n, 3.8), sharey=True, squeeze=False)
    image = None
    flows = sorted({r['q_lpm'] for r in rows})
    width = max((len(r['x_trace']) for r in rows if r.get('status') == 'ok'), default=1)
    for ax, v in zip(axes[0], study.values, strict=True):
        grid = np.full((len(flows), width), np.nan)       # a failed case: a blank row
        for r in rows:
            if r.get('status') == 'ok' and r['overrides'][study.parameter] == v:
                trace = np.asarray(r['x_trace'], dtype=float) * 1e3
                grid[flows.index(r['q_lpm']), :trace.size] = trace
        step = flows[1] - flows[0] if len(flows) > 1 else 1.0
        image = ax.imshow(grid, aspect='auto', origin='lower', cmap='gray_r', vmin=0,
                          vmax=1.8, extent=(0, duration * 1e3, flows[0] - step / 2,
                                            flows[-1] + step / 2))
        ax.set_title(f'{study.label} = {v * study.scale:g}', fontsize=9)
        ax.set_xlabel('t [ms]')
    axes[0][0].set_ylabel('Q [L/min]')
    fig.colorbar(image, ax=axes[0].tolist(), label='largest lift per ms [mm]')
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def save_rerun(study: Parametric, trajs: dict, path: Path) -> Path:
    """The lift series of the four flows, one panel each, as a Rerun recording."""
    from valve_twin.io.rerun_series import save_series
    symbol = study.label.split()[0]
    panels = {f'Q = {q:g} L/min': {f'{symbol} = {v * study.scale:g}':
                                   (trajs[v, q].t, trajs[v, q].x * 1e3)
                                   for v in study.values} for q in FLOWS_LPM}
    return save_series(path, panels, y_label='lift x [mm]')


def run_parametric(name: str, out: Path, *, quick: bool = False, scheduler: str | None = None,
                   workers: int | None = None, progress: bool = True,
                   rrd: Path | None = None) -> dict[str, Any]:
    """Compute and write the study; the summary (classes per value and flow)."""
    study = STUDIES[name]
    duration = QUICK_DURATION if quick else DEFAULT_DURATION
    map_flows = MAP_FLOWS_LPM[::5] if quick else MAP_FLOWS_LPM
    cases = _cases(study, FLOWS_LPM, duration, 0.0) + _cases(study, map_flows, duration,
                                                             MAP_RATE_HZ)
    result = run_sweep(cases, out / 'cache', scheduler=scheduler, workers=workers,
                       progress=progress)
    table_rows = result.rows[:len(study.values) * len(FLOWS_LPM)]
    map_rows = result.rows[len(table_rows):]
    trajs = _trajectories(study, duration, progress)
    out.mkdir(parents=True, exist_ok=True)
    files = [str(plot_orbits(study, trajs, out / 'orbits.png')),
             str(plot_timeseries(study, trajs, out / 'timeseries.png')),
             str(plot_spectra(study, trajs, out / 'spectra.png')),
             str(plot_map(study, map_rows, out / 'map.png', duration)),
             str(write_rows([{k: v for k, v in r.items() if k != 'x_trace'}
                             for r in result.rows], out / 'cases.parquet'))]
    if rrd is not None:
        files.append(str(save_rerun(study, trajs, rrd)))
    classes = [{'value': r['overrides'].get(study.parameter), 'q_lpm': r['q_lpm'],
                'class': r.get('class'), 'motion': r.get('motion'),
                'dominant_hz': r.get('dominant_hz'), 'amplitude': r.get('amplitude'),
                'settling_time_s': r.get('settling_time_s'),
                't_first_stop': r.get('t_first_stop'),
                'equilibrium_x': (r.get('equilibrium') or {}).get('x')}
               for r in table_rows]
    summary = {'study': name, 'parameter': study.parameter, 'values': list(study.values),
               'quick': quick, 'duration_s': duration, 'cases': classes,
               'wall_s': result.wall_s, 'workers': result.workers,
               'computed': result.computed, 'cached': result.cached, 'failed': result.failed,
               'files': files + [str(out / 'summary.json')]}
    write_summary(summary, out / 'summary.json')
    return summary
