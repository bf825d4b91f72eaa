"""SALI, the Smaller ALignment Index, exactly as the paper defines it (Sec. 2B).

Pure module. Two deviation vectors are integrated with the state and, every
`renorm_dt`, normalised to unit (scaled) length but never orthogonalised;
SALI = min(|u1 + u2|, |u1 - u2|) (Skokos 2001, J. Phys. A 34, 10029). In Hamiltonian
systems SALI stays positive on ordered orbits and falls exponentially on chaotic ones.
In dissipative systems it falls at the rate lambda_1 - lambda_2 whenever the two largest
exponents differ, on stable limit cycles too, so a small SALI is not a sign of chaos
there (docs/indicators.md). Once SALI reaches `floor` (the vectors are aligned to
rounding) the run stops: it cannot come back.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from valve_twin.chaos._intervals import run_renormalised
from valve_twin.integrate.tangent_flow import MODE_NORMALISE, TangentFlow
from valve_twin.integrate.tangent_system import TangentSystem, system_from_callables

SALI_FLOOR = 1e-16


@dataclasses.dataclass(frozen=True)
class SaliResult:
    """times (m,) measured from the end of the transient, values (m,) of SALI;
    floor_reached_at: time at which SALI reached the floor (None if it never did)."""

    times: np.ndarray
    values: np.ndarray
    floor_reached_at: float | None
    steps: int

    @property
    def final(self) -> float:
        return float(self.values[-1])

    @property
    def minimum(self) -> float:
        return float(self.values.min())

    def decay_rate(self, fraction: float = 0.5) -> float:
        """-d ln SALI / dt fitted over the last `fraction` of the record [1/time unit]."""
        sel = self.times >= self.times[-1] * (1.0 - fraction)
        if sel.sum() < 2:
            return float('nan')
        slope = np.polyfit(self.times[sel], np.log(self.values[sel]), 1)[0]
        return float(-slope)


def sali_index(u1: np.ndarray, u2: np.ndarray) -> float:
    """min(|u1 + u2|, |u1 - u2|) of two unit vectors."""
    return float(min(np.linalg.norm(u1 + u2), np.linalg.norm(u1 - u2)))


def sali_of(system: TangentSystem, y0, t_total: float, *, t_transient: float = 0.0,
            renorm_dt: float = 1.0, w0=None, t0: float = 0.0, rtol: float = 1e-8,
            floor: float = SALI_FLOOR) -> SaliResult:
    """SALI along the orbit from y0 of a prepared `TangentSystem` (see `sali`)."""
    n = system.n
    if n < 2:
        raise ValueError('SALI needs a system of dimension >= 2')
    if w0 is None:
        w0 = np.zeros((n, 2))
        w0[0, 0] = 1.0
        w0[1, 1] = 1.0
        w0 *= system.scale[:, None]
    w0 = np.asarray(w0, dtype=np.float64).reshape(n, 2)
    flow = TangentFlow(system, y0, w0, t0=t0, rtol=rtol)

    def at_floor(values):
        hits = np.flatnonzero(values <= floor)
        return int(hits[0]) if hits.size else None

    def stop(end, values):
        return at_floor(values[end >= t0 + t_transient]) is not None

    rec = run_renormalised(flow, t0, t_transient, t_total, renorm_dt, MODE_NORMALISE,
                           stop=stop)
    values = np.maximum(rec.sali, floor)
    hit = at_floor(values)
    if hit is not None:
        return SaliResult(times=rec.end[:hit + 1], values=values[:hit + 1],
                          floor_reached_at=float(rec.end[hit]), steps=rec.steps)
    return SaliResult(times=rec.end, values=values, floor_reached_at=None, steps=rec.steps)


def sali(f: Callable, jac: Callable, y0, t_total: float, *, t_transient: float = 0.0,
         renorm_dt: float = 1.0, w0=None, scale=None, rtol: float = 1e-8, atol=None,
         dfdt: Callable | None = None, floor: float = SALI_FLOOR) -> SaliResult:
    """SALI of y' = f(t, y), jac(t, y) returning arrays; w0 (n, 2): initial vectors."""
    system = system_from_callables(f, jac, y0, dfdt=dfdt, scale=scale, atol=atol, rtol=rtol)
    return sali_of(system, y0, t_total, t_transient=t_transient, renorm_dt=renorm_dt, w0=w0,
                   rtol=rtol, floor=floor)
