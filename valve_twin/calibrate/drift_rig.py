"""Synthetic rig recordings of a valve that changes mid-run (pure: numpy, scipy; the
integrator is the project's `simulate_rodas`), for testing and benchmarking the tracker.

The valve runs from rest with `before` up to `t_change` [s], then on from that state
with `after`; the sensors then measure the joined run as `synthetic_rig.make_rig` does
(the same fine grid, filters, noise, offset and drift, one seeded generator).
"""

from __future__ import annotations

import math

import numpy as np

from valve_twin.calibrate.synthetic_rig import (DEFAULT_PROFILE_LPM, default_sensors, LPM,
                                                 Sensor, sim_rate_for, SyntheticRig)
from valve_twin.core.flow_input import TABLE, TABLE_HEADER, table_flow
from valve_twin.core.params import ValveParams
from valve_twin.errors import ParameterError


def repeated_profile(times: int = 2) -> np.ndarray:
    """The default rig profile (`synthetic_rig.DEFAULT_PROFILE_LPM`, 0.4 s) `times` times
    in a row, as a flow spec [m³/s]: rest, the step into chatter, ramps, holds, each
    repeat starting where the last ended (from 2 L/min down to rest in its first 10 ms)."""
    t0, q0 = (np.array(v) for v in zip(*DEFAULT_PROFILE_LPM, strict=True))
    period = float(t0[-1])
    ts, qs = [t0], [q0]
    for k in range(1, times):
        ts.append(t0[1:] + k * period)
        qs.append(q0[1:])
    return table_flow(np.concatenate(ts), np.concatenate(qs) * LPM)


def _shifted(spec: np.ndarray, dt: float) -> np.ndarray:
    """A non-periodic table spec with its times moved dt [s] earlier."""
    if int(spec[0]) != TABLE or spec[2] != 0.0:
        raise ParameterError('make_drift_rig: the flow must be a non-periodic table '
                             '(core.flow_input.table_flow)')
    out = np.array(spec, dtype=float)
    n = int(spec[1])
    out[TABLE_HEADER:TABLE_HEADER + n] -= dt
    return out


def make_drift_rig(before: ValveParams, after: ValveParams, t_change: float,
                   flow_spec: np.ndarray, duration: float,
                   sensors: dict[str, Sensor | None] | None = None, seed: int = 0,
                   rtol: float = 1e-6) -> SyntheticRig:
    """Simulate the valve with `before` on [0, t_change] and `after` on [t_change,
    duration] [s], under flow_spec (a non-periodic `table_flow` [m³/s]), and measure it
    with sensors (as make_rig: {q, p, x: Sensor or None} over `default_sensors()`) and
    the noise of `seed`. The result's params are `after`."""
    from valve_twin.core.model import ValveModel
    from valve_twin.integrate.session import simulate_rodas
    if not (math.isfinite(t_change) and 0 < t_change < duration):
        raise ParameterError(f't_change = {t_change!r} s must lie in (0, duration = '
                             f'{duration!r} s)')
    chosen = {**default_sensors(), **(sensors or {})}
    active = {n: s for n, s in chosen.items() if s is not None}
    fine = sim_rate_for([s.rate_hz for s in active.values()])
    k_change = int(round(t_change * fine))
    t_change = k_change / fine
    spec = np.asarray(flow_spec, dtype=float)
    first = simulate_rodas(ValveModel(before), spec, t_change, rate_hz=fine, rtol=rtol)
    second = simulate_rodas(ValveModel(after), _shifted(spec, t_change),
                            duration - t_change, y0=tuple(first.y[-1]), rate_hz=fine,
                            rtol=rtol)
    y = np.concatenate([first.y, second.y[1:]])
    q = np.concatenate([first.q, second.q[1:]])
    truth = {'q': q, 'p': y[:, 2], 'x': y[:, 0]}
    rng = np.random.default_rng(seed)
    signals, clean, filtered, sigma = {}, {}, {}, {}
    for name in ('q', 'p', 'x'):                     # make_rig's order: its noise per seed
        if name not in active:
            continue
        m = active[name].measure(1.0 / fine, truth[name], rng)
        signals[name] = (m['t'], m['measured'])
        clean[name], filtered[name], sigma[name] = m['clean'], m['filtered'], m['sigma']
    return SyntheticRig(params=after, flow_spec=spec, sensors=active, seed=seed,
                        duration=float(duration), sim_rate_hz=fine, signals=signals,
                        clean=clean, filtered=filtered, sigma=sigma)
