"""Chaos indicators of one valve run: Lyapunov spectrum, SALI, dominant frequency, class.

Pure module. A run from the paper's initial state (seated, at rest, zero gauge pressure,
flow stepped on at t = 0) is integrated with its deviation vectors; the exponents and SALI
are taken after t_transient, the spectrum of x over the same span. Classes:

- fixed_point: the lift settles (peak-to-peak below SETTLED_AMPLITUDE of the stroke over
  the last quarter of the run);
- periodic / chaotic: sustained motion with lambda_1 per dominant period below / above
  MonitorConfig.chaos_per_cycle (the same threshold as the online alarm);
- transient_chaos: fixed_point or periodic in the end, but finite-time exponents above
  the threshold in consecutive windows before t_transient.
SALI is reported, never used to classify (docs/indicators.md).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from valve_twin.chaos.lyapunov import LyapunovResult, finite_time_exponents, lyapunov_spectrum_of
from valve_twin.chaos.sali import SaliResult, sali_of
from valve_twin.chaos.spectra import summarize
from valve_twin.core.model import ValveModel
from valve_twin.integrate.valve_tangent import valve_tangent_system
from valve_twin.monitor.config import MonitorConfig
from valve_twin.monitor.detector import BANDS_HZ

SETTLED_AMPLITUDE = 1e-3
"""Peak-to-peak lift, fraction of the stroke, below which the valve counts as settled."""
RENORM_DT = 2e-5
"""[s] renormalisation interval (the contact mode spreads the exponents by ~1e6 1/s)."""
SAMPLE_RATE = 20000.0
"""[Hz] rate of the lift samples for the spectrum."""


@dataclasses.dataclass(frozen=True)
class IndicatorReport:
    """Everything `valve-twin indicators` reports, plus the histories for the figures."""

    exponents: np.ndarray            # [1/s], descending, over [t_transient, duration]
    sali_final: float
    sali_min: float
    dominant_hz: float
    peak_fraction: float
    amplitude: float                 # peak-to-peak lift over the last quarter / stroke
    lambda_1_per_cycle: float
    trace_average: float             # [1/s], equals the exponent sum
    cls: str
    lyapunov: LyapunovResult
    sali: SaliResult
    window_t: np.ndarray             # finite-time exponent windows: end [s]
    window_lambda_1: np.ndarray      # [1/s]
    t_transient: float

    def as_dict(self) -> dict:
        return {'exponents': [float(v) for v in self.exponents],
                'exponent_sum': float(self.exponents.sum()),
                'trace_average': self.trace_average,
                'sali_final': self.sali_final, 'sali_min': self.sali_min,
                'dominant_hz': self.dominant_hz, 'peak_fraction': self.peak_fraction,
                'amplitude_of_stroke': self.amplitude,
                'lambda_1_per_cycle': self.lambda_1_per_cycle, 'class': self.cls,
                't_transient': self.t_transient,
                'steps': self.lyapunov.steps}


def classify(amplitude: float, per_cycle: float, early_per_cycle: np.ndarray,
             config: MonitorConfig) -> str:
    """The class of a run from its amplitude, lambda_1 per cycle and early windows."""
    threshold = config.chaos_per_cycle
    if amplitude >= SETTLED_AMPLITUDE and per_cycle > threshold:
        return 'chaotic'
    final = 'fixed_point' if amplitude < SETTLED_AMPLITUDE else 'periodic'
    hot = early_per_cycle > threshold
    streak = best = 0
    for flag in hot:
        streak = streak + 1 if flag else 0
        best = max(best, streak)
    return 'transient_chaos' if best >= config.chaos_windows else final


def analyse_run(model: ValveModel, flow_spec: np.ndarray, duration: float, *,
                t_transient: float | None = None, rtol: float = 1e-6,
                config: MonitorConfig | None = None,
                progress: Callable[[float], None] | None = None) -> IndicatorReport:
    """Lyapunov spectrum, SALI, spectrum and class of the run over [0, duration] s."""
    if not (duration > 0 and math.isfinite(duration)):
        raise ValueError(f'duration = {duration} s must be positive')
    t_tr = 0.5 * duration if t_transient is None else float(t_transient)
    if not 0 <= t_tr < duration:
        raise ValueError(f't_transient = {t_tr} s must lie in [0, duration)')
    config = config or MonitorConfig()
    system = valve_tangent_system(model, flow_spec, rtol=rtol)
    y0 = np.zeros(3)
    lyap = lyapunov_spectrum_of(system, y0, duration, renorm_dt=RENORM_DT, rtol=rtol,
                                sample_dt=1.0 / SAMPLE_RATE, progress=progress)
    after = lyap.times > t_tr
    span = lyap.times[after][-1] - (lyap.times[after][0] - lyap.durations[after][0])
    exponents = np.sort(lyap.log_stretch[after].sum(axis=0) / span)[::-1]
    trace_avg = float((lyap.trace_average[-1] * lyap.times[-1]
                       - lyap.trace_average[~after][-1] * lyap.times[~after][-1]) / span
                      ) if (~after).any() else float(lyap.trace_average[-1])
    t, x = lyap.samples_t, lyap.samples_y[:, 0]
    stroke = model.params.lift_max - model.params.lift_min
    tail = x[t >= duration * 0.75]
    amplitude = float(np.ptp(tail) / stroke) if tail.size else 0.0
    summary = summarize(x[t >= t_tr], SAMPLE_RATE, bands=BANDS_HZ, segment=4096)
    f_dom = summary.dominant_hz if amplitude >= SETTLED_AMPLITUDE else float('nan')
    period = 1.0 / f_dom if f_dom > 0 else float('nan')
    per_cycle = float(exponents[0] * period) if math.isfinite(period) else float('nan')
    early_period = period
    if not math.isfinite(early_period) and t_tr > 0:        # the transient's own period
        f_early = summarize(x[t < t_tr], SAMPLE_RATE, segment=4096).dominant_hz
        early_period = 1.0 / f_early if f_early > 0 else float('nan')
    window = (8.0 * early_period if math.isfinite(early_period)
              else max(duration / 20, RENORM_DT * 10))
    w_t, w_val = finite_time_exponents(lyap, window)
    early = w_val[w_t <= t_tr, 0] * (early_period if math.isfinite(early_period) else 0.0)
    sal = sali_of(system, y0, duration - t_tr, t_transient=t_tr, renorm_dt=RENORM_DT,
                  rtol=rtol)
    cls = classify(amplitude, per_cycle if math.isfinite(per_cycle) else -np.inf, early,
                   config)
    return IndicatorReport(exponents=exponents, sali_final=sal.final, sali_min=sal.minimum,
                           dominant_hz=f_dom, peak_fraction=summary.peak_fraction,
                           amplitude=amplitude, lambda_1_per_cycle=per_cycle,
                           trace_average=trace_avg, cls=cls, lyapunov=lyap, sali=sal,
                           window_t=w_t, window_lambda_1=w_val[:, 0], t_transient=t_tr)
