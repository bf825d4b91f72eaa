"""Chaos indicators of one valve run: Lyapunov spectrum, SALI, dominant frequency, class.

Pure module. A run from the paper's initial state (seated, at rest, zero gauge pressure,
flow stepped on at t = 0) is integrated with its deviation vectors; the exponents and SALI
are taken after t_transient, the spectrum of x over the same span. Classes:

- fixed_point: the lift settles (peak-to-peak below SETTLED_AMPLITUDE of the stroke over
  the last quarter of the run); exponents: real parts of the Jacobian's eigenvalues there;
- periodic / chaotic: sustained motion with lambda_1 per dominant period below / above
  CHAOS_PER_CYCLE_LONG_RUN;
- transient_chaos: fixed_point or periodic in the end, but finite-time exponents (windows
  of 8 periods) above MonitorConfig.chaos_per_cycle, the online alarm's threshold, in
  MonitorConfig.chaos_windows consecutive windows before t_transient.
SALI is reported, never used to classify (docs/indicators.md).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
from scipy.linalg import expm

from valve_twin.chaos.lyapunov import LyapunovResult, finite_time_exponents, lyapunov_spectrum_of
from valve_twin.chaos.sali import SALI_FLOOR, sali_index, sali_of
from valve_twin.chaos.spectra import summarize
from valve_twin.core.flow_input import flow_at
from valve_twin.core.model import ValveModel
from valve_twin.integrate.session import simulate_rodas
from valve_twin.integrate.valve_tangent import RENORM_DT, valve_tangent_system
from valve_twin.monitor.config import MonitorConfig
from valve_twin.monitor.detector import BANDS_HZ
from valve_twin.studies.defaults import INDICATOR_SAMPLE_RATE_HZ

CHAOS_PER_CYCLE_LONG_RUN = 0.02
"""lambda_1 per dominant period above which a long-run exponent means chaos. Deviation
vectors through impacts need rtol ~1e-9 (DEFAULT_RTOL): there a periodic 6.6 kHz chatter
cycle gives lambda_1 T = 0.006 (0.25 at rtol 1e-6); windowed estimates are noisier and
use MonitorConfig.chaos_per_cycle (docs/indicators.md)."""
DEFAULT_RTOL = 1e-9
SETTLED_AMPLITUDE = 1e-3
"""Peak-to-peak lift, fraction of the stroke, below which the valve counts as settled."""
SAMPLE_RATE = INDICATOR_SAMPLE_RATE_HZ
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
    motion: str                      # the final motion: fixed_point, periodic or chaotic
    lyapunov: LyapunovResult         # the tangent run (only while the valve moves if settled)
    sali_times: np.ndarray           # [s] since t_transient
    sali_values: np.ndarray
    window_t: np.ndarray             # finite-time exponent windows: end [s]
    window_lambda_1: np.ndarray      # [1/s]
    t_transient: float
    exponents_method: str            # 'benettin' or 'eigenvalues' (of a settled state)

    def as_dict(self) -> dict:
        return {'exponents': [float(v) for v in self.exponents],
                'exponent_sum': float(self.exponents.sum()),
                'trace_average': self.trace_average,
                'sali_final': self.sali_final, 'sali_min': self.sali_min,
                'dominant_hz': self.dominant_hz, 'peak_fraction': self.peak_fraction,
                'amplitude_of_stroke': self.amplitude,
                'lambda_1_per_cycle': self.lambda_1_per_cycle, 'class': self.cls,
                'motion': self.motion,
                't_transient': self.t_transient, 'exponents_method': self.exponents_method,
                'steps': self.lyapunov.steps}


def final_motion(amplitude: float, per_cycle: float) -> str:
    """fixed_point, periodic or chaotic: the motion at the end of the run."""
    if amplitude < SETTLED_AMPLITUDE:
        return 'fixed_point'
    return 'chaotic' if per_cycle > CHAOS_PER_CYCLE_LONG_RUN else 'periodic'


def classify(amplitude: float, per_cycle: float, early_per_cycle: np.ndarray,
             config: MonitorConfig) -> str:
    """The class of a run from its amplitude, lambda_1 per cycle and early windows."""
    final = final_motion(amplitude, per_cycle)
    if final == 'chaotic':
        return final
    hot = early_per_cycle > config.chaos_per_cycle
    streak = best = 0
    for flag in hot:
        streak = streak + 1 if flag else 0
        best = max(best, streak)
    return 'transient_chaos' if best >= config.chaos_windows else final


def _fixed_point_sali(jac: np.ndarray, scale: np.ndarray, span: float,
                      intervals: int = 200) -> tuple[np.ndarray, np.ndarray]:
    """SALI of the linear tangent flow w' = J w of a settled state, exactly (expm)."""
    step = expm(jac * (span / intervals))
    d = 1.0 / scale
    w = np.eye(3)[:, :2] * scale[:, None]
    times, values = [], []
    for i in range(1, intervals + 1):
        w = step @ w
        u = d[:, None] * w
        u /= np.linalg.norm(u, axis=0)
        w = u * scale[:, None]
        times.append(i * span / intervals)
        values.append(max(sali_index(u[:, 0], u[:, 1]), SALI_FLOOR))
    return np.array(times), np.array(values)


def analyse_run(model: ValveModel, flow_spec: np.ndarray, duration: float, *,
                t_transient: float | None = None, rtol: float = DEFAULT_RTOL,
                config: MonitorConfig | None = None,
                progress: Callable[[float], None] | None = None) -> IndicatorReport:
    """Lyapunov spectrum, SALI, spectrum and class of the run over [0, duration] s.

    A run that settles (a fixed point, on a stop or between them) has as exponents the
    real parts of the Jacobian's eigenvalues at the settled state (Oseledets), and its
    SALI follows the linear flow exactly (matrix exponential): the deviation vectors are
    then integrated only while the valve still moves, since the lightly damped contact
    mode of a poppet pinned on a stop would otherwise force sub-microsecond steps on them.
    """
    if not (duration > 0 and math.isfinite(duration)):
        raise ValueError(f'duration = {duration} s must be positive')
    t_tr = 0.5 * duration if t_transient is None else float(t_transient)
    if not 0 <= t_tr < duration:
        raise ValueError(f't_transient = {t_tr} s must lie in [0, duration)')
    config = config or MonitorConfig()
    traj = simulate_rodas(model, flow_spec, duration, rate_hz=SAMPLE_RATE, rtol=rtol)
    t, x = traj.t, traj.x
    stroke = model.params.stroke
    tail = x[t >= duration * 0.75]
    amplitude = float(np.ptp(tail) / stroke) if tail.size else 0.0
    settled = amplitude < SETTLED_AMPLITUDE
    t_moving = duration
    if settled:
        moving = np.abs(x - x[-1]) > 0.5 * SETTLED_AMPLITUDE * stroke
        t_moving = min(duration, (t[moving][-1] if moving.any() else 0.0) + 1e-3)
    system = valve_tangent_system(model, flow_spec, rtol=rtol)
    y0 = np.zeros(3)
    lyap = lyapunov_spectrum_of(system, y0, t_moving, renorm_dt=min(RENORM_DT, t_moving / 4),
                                rtol=rtol, progress=progress)
    if settled:
        y_end = traj.y[-1]
        q_end = float(flow_at(duration, flow_spec))
        jac = model.jacobian(y_end, q_end)
        exponents = np.sort(np.linalg.eigvals(jac).real)[::-1]
        trace_avg = float(np.trace(jac))
        sali_t, sali_v = _fixed_point_sali(jac, system.scale, duration - t_tr)
    else:
        after = lyap.times > t_tr
        span = lyap.times[after][-1] - (lyap.times[after][0] - lyap.durations[after][0])
        exponents = np.sort(lyap.log_stretch[after].sum(axis=0) / span)[::-1]
        before = ~after
        trace_avg = float((lyap.trace_average[-1] * lyap.times[-1]
                           - lyap.trace_average[before][-1] * lyap.times[before][-1]) / span
                          ) if before.any() else float(lyap.trace_average[-1])
        sal = sali_of(system, y0, duration - t_tr, t_transient=t_tr, renorm_dt=RENORM_DT,
                      rtol=rtol)
        sali_t, sali_v = sal.times, sal.values
    summary = summarize(x[t >= t_tr], SAMPLE_RATE, bands=BANDS_HZ, segment=4096)
    f_dom = float('nan') if settled else summary.dominant_hz
    period = 1.0 / f_dom if f_dom > 0 else float('nan')
    per_cycle = float(exponents[0] * period) if math.isfinite(period) else float('nan')
    early_period = period
    if not math.isfinite(early_period) and t_tr > 0:        # the transient's own period
        f_early = summarize(x[t < min(t_tr, t_moving)], SAMPLE_RATE, segment=4096).dominant_hz
        early_period = 1.0 / f_early if f_early > 0 else float('nan')
    window = (config.ftle_cycles * early_period if math.isfinite(early_period)
              else max(duration / 20, RENORM_DT * 10))
    w_t, w_val = finite_time_exponents(lyap, window)
    early = w_val[w_t <= t_tr, 0] * (early_period if math.isfinite(early_period) else 0.0)
    lam_t = per_cycle if math.isfinite(per_cycle) else -np.inf
    cls = classify(amplitude, lam_t, early, config)
    return IndicatorReport(exponents=exponents, sali_final=float(sali_v[-1]),
                           sali_min=float(sali_v.min()), dominant_hz=f_dom,
                           peak_fraction=summary.peak_fraction, amplitude=amplitude,
                           lambda_1_per_cycle=per_cycle, trace_average=trace_avg, cls=cls,
                           motion=final_motion(amplitude, lam_t),
                           lyapunov=lyap, sali_times=sali_t, sali_values=sali_v,
                           window_t=w_t, window_lambda_1=w_val[:, 0], t_transient=t_tr,
                           exponents_method='eigenvalues' if settled else 'benettin')
