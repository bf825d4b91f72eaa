"""Calibrate the twin from a rig recording: layout, fit, discharge-law choice, held-out
score, and the summary a reader gets (pure: no ROS).

`calibrate(rig, names, start, ...)` returns a `Calibration`; `summary()` is what
`summary.json` holds, `params_yaml()` the params file that `--params` loads.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable

import numpy as np

from valve_twin.calibrate.fit import Fit, Signals, fit, UNIDENTIFIABLE_LOG_SD
from valve_twin.calibrate.pieces import Layout, layout
from valve_twin.calibrate.rig_data import RigData
from valve_twin.calibrate.shooting import Filters, transducer
from valve_twin.calibrate.fit_names import LAW, LAW_MARGIN, check_names  # noqa: F401
from valve_twin.core.params import DISCHARGE_LAWS, ValveParams, describe, field_names
from valve_twin.errors import ParameterError

@dataclasses.dataclass(frozen=True)
class Calibration:
    """A calibration: the layout read from the recording, the chosen fit, the fits of
    each discharge law tried (`laws`: law -> (Fit, chi-square at the layout's noise)),
    the held-out score and the inputs."""

    rig: RigData
    layout: Layout
    fit: Fit
    laws: dict[str, tuple[Fit, float]]
    law_choice: str
    start: ValveParams
    filters: Filters
    held_out: dict[str, Any]

    @property
    def params(self) -> ValveParams:
        return self.fit.params

    def summary(self) -> dict[str, Any]:
        """summary.json: each parameter's estimate, interval and what informed it, the
        discharge law's choice, the nuisances, the layout, the held-out score."""
        f = self.fit
        units = {k: v['unit'] for k, v in describe(self.start).items()}
        params = {}
        for n in f.names:
            params[n] = {
                'value': f.values[n] if f.identifiable[n] else None,
                'unit': units[n],
                'start': float(getattr(self.start, n)),
                'identifiable': f.identifiable[n],
                'interval_95': list(f.interval[n]) if f.identifiable[n] else None,
                'relative_std': f.log_sd[n] if f.identifiable[n] else None,
                'informed_by': f.information.get(n, {}),
                'note': None if f.identifiable[n] else (
                    'not identifiable from this recording (relative std above '
                    f'{UNIDENTIFIABLE_LOG_SD}); held at its start value'),
            }
        if LAW in self.laws or len(self.laws) > 1:
            params[LAW] = {'value': self.law_choice, 'chi2': {k: v[1] for k, v in
                                                               self.laws.items()},
                           'note': self._law_note()}
        lay = f.layout or self.layout
        step_sd = f.step_time_sd or tuple(st.t_sd for st in lay.steps)
        return {
            'recording': self.rig.source,
            'parameters': params,
            'nuisance': {k: {'value': v[0], 'std': v[1],
                             'unit': {'p_offset': 'Pa', 'p_drift': 'Pa/s',
                                      'x_offset': 'm'}[k]} for k, v in f.nuisance.items()},
            'noise_std': {'from_signal': lay.sigma, 'from_residuals': f.sigma},
            'fit': {'chi2': f.chi2, 'n': f.n, 'chi2_per_sample': f.chi2 / max(f.n, 1),
                    'residual_std_over_noise': self.misfit(),
                    'restarted': f.restarted, 'suspect': f.suspect,
                    'twin_runs': f.evaluations, 'correlation': f.correlation.tolist(),
                    'correlation_order': list(f.names)},
            'layout': {
                'flow_steps': [{'between_s': [st.t_before, st.t_after], 'at_s': st.t,
                                'at_std_s': sd, 'q_before_m3s': st.q_before,
                                'q_after_m3s': st.q_after}
                               for st, sd in zip(lay.steps, step_sd, strict=True)],
                'flow_lines': [{'span_s': [ln.t0, ln.t1], 'mean_m3s': ln.mean,
                                'slope_m3s2': ln.slope, 'samples': ln.n} for ln in lay.flow_lines],
                'chatter_s': [list(s) for s in lay.chatter],
                'pieces': [dataclasses.asdict(p) for p in lay.pieces]},
            'sensors': {'p_bandwidth_hz': self.filters.p.bandwidth_hz,
                        'x_bandwidth_hz': None if self.filters.x is None
                        else self.filters.x.bandwidth_hz},
            'held_out': self.held_out,
        }

    def misfit(self) -> dict[str, float]:
        """Each signal's residual std at the fit over its sensor noise std (1: the twin
        explains everything but the noise; the flow's own error makes it a little more)."""
        return {k: v / self.layout.sigma[k] for k, v in self.fit.sigma.items()
                if self.layout.sigma.get(k, 0) > 0}

    def _law_note(self) -> str:
        if len(self.laws) < 2:
            return f'{self.law_choice} (the only law tried)'
        chi = sorted((v[1], k) for k, v in self.laws.items())
        gap = chi[1][0] - chi[0][0]
        if gap <= LAW_MARGIN:
            return (f'not distinguished by this recording (chi2 differs by {gap:.1f}); '
                    f'kept {self.law_choice}')
        return f'{chi[0][1]}: chi2 lower by {gap:.1f}'

    def params_yaml(self) -> str:
        """A params file (ROS layout) with the calibrated values; a value not identified
        is left out, so it keeps the value it had."""
        f = self.fit
        lines = [f'# Calibrated from {self.rig.source} by valve-twin calibrate.',
                 '# Values not identifiable from the recording are left out.', '/**:',
                 '  ros__parameters:']
        changed = {n: f.values[n] for n in f.names if f.identifiable[n]}
        start = {n: getattr(self.start, n) for n in field_names()}
        base = {n: v for n, v in start.items() if v != getattr(ValveParams(), n)}
        for n, v in {**base, **changed}.items():
            if n == LAW:
                continue
            lines.append(f'    {n}: {v!r}')
        if LAW in f.names or self.law_choice != ValveParams().discharge_law:
            lines.append(f'    {LAW}: {self.law_choice}')
        return '\n'.join(lines) + '\n'


def _chi2_at_layout_noise(f: Fit, rig_signals: Signals, lay: Layout) -> float:
    p_pred, x_pred, pm, xm = f.prediction
    off, drift = f.nuisance['p_offset'][0], f.nuisance['p_drift'][0]
    r = (rig_signals.p - p_pred - off - drift * rig_signals.tp)[pm] / lay.sigma['p']
    total = float(r @ r)
    if rig_signals.x is not None:
        rx = (rig_signals.x - x_pred - f.nuisance['x_offset'][0])[xm] / lay.sigma['x']
        total += float(rx @ rx)
    return total


def calibrate(rig: RigData, names: tuple[str, ...], start: ValveParams,
              p_bandwidth_hz: float | None = None, p_order: int = 1,
              x_bandwidth_hz: float | None = None,
              progress: Callable[[str], None] = lambda _: None) -> Calibration:
    """Fit `names` to the recording `rig` from the parameters `start`; the pressure (and
    lift) transducers' filters given by their bandwidths [Hz] (None: no filter)."""
    tp, pm = rig.series['p']
    tx, xm = rig.series['x'] if 'x' in rig.series else (None, None)
    series = {k: v for k, v in rig.series.items() if k in ('q', 'p', 'x')}
    lay = layout(series, p_bandwidth_hz, p_order)
    progress(f'layout: {len(lay.steps)} flow step(s), {len(lay.chatter)} chattering '
             f'span(s), {len(lay.pieces)} piece(s) compared')
    if not lay.pieces:
        raise ParameterError(f'{rig.source}: nothing to compare: the recording chatters '
                             'throughout or is shorter than a piece')
    filters = Filters(transducer(rig.rates['p'], p_bandwidth_hz, p_order),
                      None if tx is None else transducer(rig.rates['x'], x_bandwidth_hz))
    signals = Signals(np.asarray(tp), np.asarray(pm),
                      None if tx is None else np.asarray(tx),
                      None if xm is None else np.asarray(xm))
    fitted = tuple(n for n in names if n != LAW)
    laws_to_try = DISCHARGE_LAWS if LAW in names else (start.discharge_law,)
    laws = {}
    for law in laws_to_try:
        progress(f'discharge law {law}')
        f = fit(start.replace(discharge_law=law), fitted, lay, signals, filters,
                progress=progress)
        laws[law] = (f, _chi2_at_layout_noise(f, signals, lay))
    ranked = sorted(laws, key=lambda k: laws[k][1])
    choice = ranked[0]
    if len(ranked) > 1 and laws[ranked[1]][1] - laws[choice][1] <= LAW_MARGIN:
        choice = start.discharge_law
    chosen = laws[choice][0]
    return Calibration(rig=rig, layout=lay, fit=chosen, laws=laws, law_choice=choice,
                       start=start, filters=filters,
                       held_out=held_out_score(chosen.params, lay, signals))


def span_twin(params: ValveParams, lay: Layout, tp: np.ndarray, a: float, b: float
              ) -> tuple[np.ndarray, np.ndarray]:
    """The calibrated twin's pressure [Pa] at the times tp [s] over the span (a, b) [s],
    simulated from its equilibrium at a under the same flow, unfiltered, and the mask of
    the samples compared (from 2 ms after a)."""
    from valve_twin.calibrate.pieces import Piece
    from valve_twin.calibrate.shooting import predict
    rate = 1.0 / float(np.median(np.diff(tp)))
    span = dataclasses.replace(lay, pieces=[Piece(a, b, a + 2e-3, 'chatter')])
    p_twin, _, mask, _ = predict(params, span, tp, None, Filters(transducer(rate, None)))
    return p_twin, mask


def spectrum(p: np.ndarray, rate: float) -> tuple[np.ndarray, np.ndarray]:
    """Welch spectrum (frequencies [Hz], PSD [Pa²/Hz]) of a pressure span about its mean."""
    from scipy.signal import welch
    return welch(p - p.mean(), fs=rate, nperseg=min(256, p.size))


def held_out_score(params: ValveParams, lay: Layout, signals: Signals) -> dict[str, Any]:
    """The chattering spans, never fitted: the measured pressure's dominant frequency [Hz]
    and its spread (5-95 % range [Pa]) against the calibrated twin's (`span_twin`)."""
    out = []
    rate = 1.0 / float(np.median(np.diff(signals.tp)))
    for a, b in lay.chatter:
        if b - a < 10e-3:
            continue
        p_twin, sel = span_twin(params, lay, signals.tp, a, b)
        row = {'span_s': [a, b]}
        for name, p in (('measured', signals.p[sel]), ('twin', p_twin[sel])):
            f, pxx = spectrum(p, rate)
            row[name] = {'dominant_hz': float(f[int(np.argmax(pxx[1:])) + 1]),
                         'range_5_95_pa': float(np.percentile(p, 95) - np.percentile(p, 5))}
        row['frequency_ratio'] = row['twin']['dominant_hz'] / row['measured']['dominant_hz']
        out.append(row)
    return {'what': 'chattering spans (not fitted): dominant frequency and 5-95 % pressure '
                    'range, measured and calibrated twin',
            'spans': out} if out else {'what': 'no chattering span long enough (10 ms)',
                                       'spans': []}
