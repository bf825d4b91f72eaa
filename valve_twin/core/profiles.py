"""Dynamometer flow-rate profiles by name: constant, step, ramp, sine, chirp, sequence, table.

Pure module (numpy). `build_profile(kind, **params)` validates the parameters (SI units:
flows in m^3/s, times in s, frequencies in Hz) and returns a flow spec that
`core.flow_input.flow_at` evaluates and the integrator follows. The damper dyno's
standard excitation is `sine` at 8 Hz; negative values are rebound flow.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from valve_twin.core import flow_input as fi
from valve_twin.errors import ParameterError

PROFILE_PARAMS: dict[str, dict[str, Any]] = {
    'constant': {'q': 0.0},
    'step': {'q0': 0.0, 'q1': None, 't_step': 0.0},
    'ramp': {'q0': 0.0, 'q1': None, 't_start': 0.0, 't_end': None},
    'sine': {'amplitude': None, 'frequency': 8.0, 'offset': 0.0, 'phase': 0.0},
    'chirp': {'amplitude': None, 'f0': 1.0, 'f1': 20.0, 'duration': None, 'offset': 0.0},
    'sequence': {'levels': None, 'dwell': None, 'loop': False},
    'table': {'times': None, 'values': None, 'period': 0.0, 'hold': False},
}
"""Parameters of each profile kind and their defaults (None: required)."""


def _number(kind: str, name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(value):
        raise ParameterError(f'profile {kind}: {name} = {value!r} must be a finite number')
    return float(value)


def _positive(kind: str, name: str, value: Any) -> float:
    value = _number(kind, name, value)
    if value <= 0:
        raise ParameterError(f'profile {kind}: {name} = {value:g} must be positive')
    return value


def build_profile(kind: str, **params: Any) -> np.ndarray:
    """Flow spec of a named profile; unknown kinds or parameters raise ParameterError."""
    if kind not in PROFILE_PARAMS:
        raise ParameterError(f'unknown profile {kind!r}; known: {", ".join(PROFILE_PARAMS)}')
    allowed = PROFILE_PARAMS[kind]
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        raise ParameterError(f'profile {kind}: unknown parameter(s) {", ".join(unknown)}; '
                             f'known: {", ".join(allowed)}')
    p = {**allowed, **params}
    missing = [name for name, value in p.items() if value is None]
    if missing:
        raise ParameterError(f'profile {kind}: missing {", ".join(missing)}')
    try:
        return _BUILDERS[kind](kind, p)
    except ValueError as exc:
        if isinstance(exc, ParameterError):
            raise
        raise ParameterError(f'profile {kind}: {exc}') from None


def _constant(kind, p):
    return fi.constant_flow(_number(kind, 'q', p['q']))


def _step(kind, p):
    t_step = _number(kind, 't_step', p['t_step'])
    q0, q1 = _number(kind, 'q0', p['q0']), _number(kind, 'q1', p['q1'])
    return fi.table_flow([min(t_step, 0.0) - 1.0, t_step], [q0, q1], hold=True)


def _ramp(kind, p):
    t0, t1 = _number(kind, 't_start', p['t_start']), _number(kind, 't_end', p['t_end'])
    if t1 <= t0:
        raise ParameterError(f'profile ramp: t_end = {t1:g} s must exceed t_start = {t0:g} s')
    return fi.table_flow([t0, t1], [_number(kind, 'q0', p['q0']), _number(kind, 'q1', p['q1'])])


def _sine(kind, p):
    return fi.sine_flow(_number(kind, 'amplitude', p['amplitude']),
                        _positive(kind, 'frequency', p['frequency']),
                        offset=_number(kind, 'offset', p['offset']),
                        phase_rad=_number(kind, 'phase', p['phase']))


def _chirp(kind, p):
    return fi.chirp_flow(_number(kind, 'amplitude', p['amplitude']),
                         _positive(kind, 'f0', p['f0']), _positive(kind, 'f1', p['f1']),
                         _positive(kind, 'duration', p['duration']),
                         offset=_number(kind, 'offset', p['offset']))


def _sequence(kind, p):
    levels = [_number(kind, 'levels', v) for v in np.atleast_1d(p['levels'])]
    dwell = _positive(kind, 'dwell', p['dwell'])
    times = dwell * np.arange(len(levels))
    period = dwell * len(levels) if p['loop'] else 0.0
    return fi.table_flow(times, levels, period=period, hold=True)


def _table(kind, p):
    return fi.table_flow(p['times'], p['values'], period=_number(kind, 'period', p['period']),
                         hold=bool(p['hold']))


_BUILDERS = {'constant': _constant, 'step': _step, 'ramp': _ramp, 'sine': _sine,
             'chirp': _chirp, 'sequence': _sequence, 'table': _table}
