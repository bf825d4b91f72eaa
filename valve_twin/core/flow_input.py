"""Flow-rate inputs Q(t) [m^3/s] as flat float64 specs that numba code can evaluate.

Pure module (numpy + numba's `register_jitable`). A spec is a 1-D array whose first entry
is the kind; `flow_at(t, spec)` and `flow_slope(t, spec)` evaluate Q(t) [m^3/s] and
dQ/dt [m^3/s^2] from Python (scalars) or inside compiled integrators.

Kinds and layouts::

    CONSTANT  [0, q]
    SINE      [1, offset, amplitude, frequency_hz, phase_rad]   q = offset + A sin(2 pi f t + phi)
    TABLE     [2, n, period, hold, t_0 .. t_(n-1), q_0 .. q_(n-1)]
              piecewise linear (hold = 0) or piecewise constant (hold = 1, each value
              kept until the next time), held beyond the ends; with period > 0 the table
              repeats with that period [s]
    CHIRP     [3, offset, amplitude, f0_hz, f1_hz, duration]
              linear sweep f0 -> f1 over [0, duration], then a sine at f1 with
              continuous phase
"""

from __future__ import annotations

import math

import numpy as np
from numba.extending import register_jitable

CONSTANT, SINE, TABLE, CHIRP = 0, 1, 2, 3
TABLE_HEADER = 4          # kind, n, period, hold


def constant_flow(q: float) -> np.ndarray:
    """Q(t) = q [m^3/s] for all t (the paper's step applied at t = 0 from rest)."""
    return np.array([CONSTANT, float(q)])


def sine_flow(amplitude: float, frequency_hz: float, offset: float = 0.0,
              phase_rad: float = 0.0) -> np.ndarray:
    """Q(t) = offset + amplitude sin(2 pi f t + phase) [m^3/s]; negative half-waves allowed."""
    if not frequency_hz > 0 or not math.isfinite(frequency_hz):
        raise ValueError(f'frequency_hz = {frequency_hz} Hz must be positive and finite')
    return np.array([SINE, offset, amplitude, frequency_hz, phase_rad], dtype=float)


def table_flow(times, values, period: float = 0.0, hold: bool = False) -> np.ndarray:
    """Q through (times [s], values [m^3/s]): linear, or held until the next time if hold.

    The table repeats with period [s] if period > 0 (it must then cover the period).
    """
    times = np.asarray(times, dtype=float)
    values = np.asarray(values, dtype=float)
    if times.ndim != 1 or times.shape != values.shape or times.size < 1:
        raise ValueError('times and values must be 1-D arrays of the same, non-zero length')
    if np.any(np.diff(times) <= 0) or not (np.isfinite(times).all() and np.isfinite(values).all()):
        raise ValueError('times must be finite and strictly increasing; values finite')
    if not (period >= 0 and math.isfinite(period)):
        raise ValueError(f'period = {period} s must be >= 0 and finite')
    if period > 0 and times[-1] - times[0] > period:
        raise ValueError(f'the table spans {times[-1] - times[0]} s, '
                         f'more than period = {period} s')
    return np.concatenate([[TABLE, times.size, period, 1.0 if hold else 0.0], times, values])


def chirp_flow(amplitude: float, f0_hz: float, f1_hz: float, duration: float,
               offset: float = 0.0) -> np.ndarray:
    """Linear frequency sweep f0 -> f1 [Hz] over duration [s], then a sine at f1."""
    if not (f0_hz > 0 and f1_hz > 0 and duration > 0):
        raise ValueError('chirp frequencies [Hz] and duration [s] must be positive')
    return np.array([CHIRP, offset, amplitude, f0_hz, f1_hz, duration], dtype=float)


@register_jitable(inline='always')
def _table_position(t, spec):
    n = int(spec[1])
    period = spec[2]
    h = TABLE_HEADER
    t0 = spec[h]
    if period > 0.0:
        t = t0 + (t - t0) % period
    times = spec[h:h + n]
    values = spec[h + n:h + 2 * n]
    if t <= times[0]:
        return values[0], 0.0
    if t >= times[n - 1]:
        return values[n - 1], 0.0
    i = np.searchsorted(times, t, side='right') - 1
    if spec[3] > 0.0:
        return values[i], 0.0
    slope = (values[i + 1] - values[i]) / (times[i + 1] - times[i])
    return values[i] + slope * (t - times[i]), slope


@register_jitable(inline='always')
def _chirp_phase(t, spec):
    """Phase [rad] and instantaneous angular frequency [rad/s] of a CHIRP spec."""
    f0, f1, dur = spec[3], spec[4], spec[5]
    if t <= dur:
        rate = (f1 - f0) / dur
        return 2.0 * np.pi * (f0 * t + 0.5 * rate * t * t), 2.0 * np.pi * (f0 + rate * t)
    return 2.0 * np.pi * (0.5 * (f0 + f1) * dur + f1 * (t - dur)), 2.0 * np.pi * f1


@register_jitable(inline='always')
def flow_at(t, spec):
    """Q(t) [m^3/s]."""
    kind = int(spec[0])
    if kind == CONSTANT:
        return spec[1]
    if kind == SINE:
        return spec[1] + spec[2] * np.sin(2.0 * np.pi * spec[3] * t + spec[4])
    if kind == CHIRP:
        return spec[1] + spec[2] * np.sin(_chirp_phase(t, spec)[0])
    return _table_position(t, spec)[0]


@register_jitable(inline='always')
def flow_slope(t, spec):
    """dQ/dt [m^3/s^2] (one-sided at table corners)."""
    kind = int(spec[0])
    if kind == CONSTANT:
        return 0.0
    if kind == SINE:
        w = 2.0 * np.pi * spec[3]
        return spec[2] * w * np.cos(w * t + spec[4])
    if kind == CHIRP:
        phase, omega = _chirp_phase(t, spec)
        return spec[2] * omega * np.cos(phase)
    return _table_position(t, spec)[1]


STEP_RISE = 1e-6
"""[s] a held table's jump, sent as samples, rises over this long (1/50 of a 20 kHz
output period): sampled at the dyno's rate alone, a step would become a ramp over one
sample period, and a heavy poppet opened by a 1 ms ramp can settle where a step makes
it chatter."""


def corners(spec: np.ndarray, t_from: float, t_to: float) -> np.ndarray:
    """Times in (t_from, t_to] [s] where a TABLE spec jumps (hold) or bends (linear),
    period repeats included; none for the smooth kinds."""
    if int(spec[0]) != TABLE:
        return np.empty(0)
    n, period = int(spec[1]), float(spec[2])
    times = spec[TABLE_HEADER:TABLE_HEADER + n]
    if period <= 0.0:
        return times[(times > t_from) & (times <= t_to)].copy()
    first = math.floor((t_from - times[0]) / period)
    last = math.floor((t_to - times[0]) / period)
    if last - first > 10000:
        raise ValueError(f'{last - first} periods of {period} s in ({t_from}, {t_to}] s')
    out = np.concatenate([times + k * period for k in range(first, last + 1)])
    return np.unique(out[(out > t_from) & (out <= t_to)])


def samples_with_corners(spec: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Q at the grid times t [s] plus at the spec's corners between them: at a jump of a
    held table, the value before it STEP_RISE earlier and the value after it at the jump;
    linear interpolation through the result is the spec to within STEP_RISE."""
    if t.size == 0:
        return t, np.empty(0)
    extra = corners(spec, float(t[0]), float(t[-1]))
    hold = int(spec[0]) == TABLE and spec[3] > 0.0
    before = extra - STEP_RISE if hold else np.empty(0)
    if extra.size:                         # a grid time at a corner (to rounding) yields
        near = np.abs(t[:, None] - np.concatenate([extra, before])[None, :]) < 1e-9
        t = t[~near.any(axis=1)]
    times = np.unique(np.concatenate([t, extra, before]))
    q = np.array([flow_at(float(ti), spec) for ti in times])
    if hold:                               # just before a jump: the old value
        idx = np.searchsorted(times, before)
        q[idx] = [flow_at(float(tb) - STEP_RISE, spec) for tb in extra]
    return times, q
