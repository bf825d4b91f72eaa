"""Resumable integration of the valve: `ValveSession` + `advance(session, t_target)`.

Pure module (numpy; the loop is compiled by numba and cached on disk). A session holds
the state, the controller state and the last step's dense output, so that a run split
into chunks (the real-time node) gives the same samples as one call (offline runs).

Tolerances: rtol, and absolute tolerances (x [m], v [m/s], p [Pa]) that default to
`default_atol(rtol)`.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from valve_twin.contract import OUTPUT_RATE_HZ
from valve_twin.core.flow_input import constant_flow
from valve_twin.core.model import ValveModel
from valve_twin.errors import IntegrationError
from valve_twin.integrate import controller
from valve_twin.integrate import driver as drv
from valve_twin.integrate.dense import N_ROWS
from valve_twin.integrate.status import Status
from valve_twin.integrate.trajectory import SolverStats, Trajectory
from valve_twin.integrate.valve_system import advance_valve, N_REGIONS, REGION_UPPER

ATOL_AT_RTOL_1E6 = np.array([1e-10, 1e-6, 0.1])
"""Absolute tolerances (m, m/s, Pa) at rtol = 1e-6, scaled in proportion to rtol."""
RTOL_FLOOR = 1e-13


def default_atol(rtol: float) -> np.ndarray:
    """Absolute tolerances (x [m], v [m/s], p [Pa]) matched to rtol."""
    return ATOL_AT_RTOL_1E6 * (rtol / 1e-6)



@dataclasses.dataclass(frozen=True)
class Chunk:
    """Samples of one advance: t [s] (n,), y (n, 3), q [m^3/s] (n,), and its cost."""

    t: np.ndarray
    y: np.ndarray
    q: np.ndarray
    status: Status
    steps: int
    rejected: int
    nfev: int
    events: int
    wall_s: float


class ValveSession:
    """State of one resumable valve integration (see `advance`)."""

    def __init__(self, model: ValveModel, flow_spec: np.ndarray | float | None = None, *,
                 y0=(0.0, 0.0, 0.0), t0: float = 0.0, rate_hz: float = OUTPUT_RATE_HZ,
                 rtol: float = 1e-6, atol=None, h_max: float = math.inf) -> None:
        y0 = np.asarray(y0, dtype=np.float64)
        if y0.shape != (3,) or not np.isfinite(y0).all():
            raise ValueError(f'y0 must be 3 finite numbers (x [m], v [m/s], p [Pa]), got {y0}')
        if not (RTOL_FLOOR <= rtol <= 1e-2):
            raise ValueError(f'rtol = {rtol} must lie in [{RTOL_FLOOR}, 1e-2]')
        if not (rate_hz > 0 and math.isfinite(rate_hz)):
            raise ValueError(f'rate_hz = {rate_hz} Hz must be positive and finite')
        if not h_max > 0:
            raise ValueError(f'h_max = {h_max} s must be positive')
        self.model = model
        self.flow_spec = self._spec(flow_spec)
        self.atol = np.asarray(default_atol(rtol) if atol is None else atol, dtype=np.float64)
        if self.atol.shape != (3,) or not (self.atol > 0).all():
            raise ValueError(f'atol must be 3 positive numbers (m, m/s, Pa), got {self.atol}')
        self.fs = np.zeros(drv.N_F)
        self.fs[[drv.F_T, drv.F_T_OLD, drv.F_T0]] = t0
        self.fs[drv.F_DT] = 1.0 / rate_hz
        self.fs[drv.F_RTOL] = rtol
        self.fs[drv.F_H_MAX] = h_max
        self.fs[drv.F_RECOVERED_AT] = np.nan
        self.ist = np.zeros(drv.N_I, dtype=np.int64)
        self.cs = np.zeros(controller.N_STATE)
        self.y = y0.copy()
        self.y_old = y0.copy()
        self.dense = np.zeros((N_ROWS, 3))
        self.h_mem = np.zeros((N_REGIONS, N_REGIONS))
        self.first_entry = np.full(N_REGIONS, -1.0)
        self._last_sample: tuple[float, np.ndarray] | None = None

    @staticmethod
    def _spec(flow_spec) -> np.ndarray:
        if flow_spec is None:
            return constant_flow(0.0)
        if np.isscalar(flow_spec):
            return constant_flow(float(flow_spec))
        return np.ascontiguousarray(flow_spec, dtype=np.float64)

    @property
    def t(self) -> float:
        """Time reached by the integration [s] (may lie beyond the last emitted sample)."""
        return float(self.fs[drv.F_T])

    @property
    def stats(self) -> dict[str, int]:
        """Cumulative counters: steps, rejected, nfev, njev (attempts), nlu, events (steps
        redone to end at a stop crossing), recoveries."""
        names = ('steps', 'rejected', 'nfev', 'njev', 'nlu', 'events', 'recoveries')
        idx = (drv.I_STEPS, drv.I_REJECTED, drv.I_NFEV, drv.I_NJEV, drv.I_NLU, drv.I_EVENTS,
               drv.I_RECOVERIES)
        return {n: int(self.ist[i]) for n, i in zip(names, idx, strict=True)}

    @property
    def t_emitted(self) -> float:
        """Time of the last emitted sample [s], or t0 before the first advance."""
        return self._last_sample[0] if self._last_sample else float(self.fs[drv.F_T0])

    @property
    def last_sample(self) -> tuple[float, np.ndarray] | None:
        """(t [s], y) of the last emitted sample, or None before the first advance."""
        return self._last_sample

    def skip_first_sample(self) -> None:
        """Do not emit the sample at t0 (it was published by the run this one continues)."""
        if self.ist[drv.I_EMITTED] == 0:
            self.ist[drv.I_EMITTED] = 1

    def set_flow(self, flow_spec) -> None:
        """Follow a new flow input from the next output sample on.

        The step in progress may already reach beyond the last emitted sample with the old
        input; the integration restarts from the last emitted sample (its dense-output
        state), so every sample after it sees the new input. The step size and
        controller memory are kept.
        """
        self.flow_spec = self._spec(flow_spec)
        if self._last_sample is None:
            return
        t_last, y_last = self._last_sample
        self.fs[[drv.F_T, drv.F_T_OLD]] = t_last
        self.fs[[drv.F_EVENT_RETRY, drv.F_H_CUT]] = 0.0
        self.fs[drv.F_RECOVERED_AT] = np.nan
        self.y[:] = y_last
        self.y_old[:] = y_last
        self.dense[:] = 0.0

    def set_model(self, model: ValveModel) -> None:
        """Use new parameters from the next output sample on (same restart as set_flow)."""
        self.model = model
        self.set_flow(self.flow_spec)

    @property
    def t_first_upper_stop(self) -> float | None:
        """First time the lift reached the upper stop [s], located on the dense output."""
        value = self.first_entry[REGION_UPPER]
        return None if value < 0 else float(value)


def advance(session: ValveSession, t_target: float, *, max_steps: int = 50_000_000,
            throw: bool = False) -> Chunk:
    """Continue the session to t_target [s]; returns the grid samples up to t_target.

    Samples lie on t0 + k / rate_hz; each is emitted exactly once over successive calls.
    On failure the chunk carries the status (and the samples up to the failure); with
    throw=True an IntegrationError is raised instead.
    """
    fs, ist = session.fs, session.ist
    next_t = fs[drv.F_T0] + ist[drv.I_EMITTED] * fs[drv.F_DT]
    capacity = max(int(math.floor((t_target - next_t) / fs[drv.F_DT] + 1e-9)) + 2, 1)
    out_t = np.empty(capacity)
    out_y = np.empty((capacity, 3))
    out_q = np.empty(capacity)
    before = ist.copy()
    wall0 = time.perf_counter()
    n = advance_valve(session.model.pv, session.flow_spec, fs, ist, session.cs, session.y,
                      session.y_old, session.dense, session.atol,
                      session.h_mem, session.first_entry,
                      float(t_target), out_t, out_y, out_q, int(max_steps))
    wall = time.perf_counter() - wall0
    status = Status(int(ist[drv.I_STATUS]))
    if throw and status != Status.SUCCESS:
        raise IntegrationError(f'valve integration stopped at t = {session.t:.6g} s: '
                               f'{status.message}')
    if n:
        session._last_sample = (float(out_t[n - 1]), out_y[n - 1].copy())
    delta = ist - before
    return Chunk(t=out_t[:n], y=out_y[:n], q=out_q[:n], status=status,
                 steps=int(delta[drv.I_STEPS]), rejected=int(delta[drv.I_REJECTED]),
                 nfev=int(delta[drv.I_NFEV]), events=int(delta[drv.I_EVENTS]), wall_s=wall)


def warm_up() -> float:
    """Compile (or load from the cache) the valve integrator; returns the seconds it took."""
    t0 = time.perf_counter()
    session = ValveSession(ValveModel(), constant_flow(1e-4), rate_hz=1e4)
    advance(session, 1e-4)
    return time.perf_counter() - t0


def simulate_rodas(model: ValveModel, flow_spec, duration: float, *, y0=(0.0, 0.0, 0.0),
                   rate_hz: float = OUTPUT_RATE_HZ, rtol: float = 1e-6, atol=None,
                   max_steps: int = 50_000_000) -> Trajectory:
    """Integrate from y0 over [0, duration] s in one call; IntegrationError on failure."""
    warm_up()
    session = ValveSession(model, flow_spec, y0=y0, rate_hz=rate_hz, rtol=rtol, atol=atol)
    chunk = advance(session, duration, max_steps=max_steps, throw=True)
    st = session.stats
    stats = SolverStats(steps=st['steps'], rejected=st['rejected'], nfev=st['nfev'],
                        njev=st['njev'], nlu=st['nlu'], wall_s=chunk.wall_s)
    return Trajectory(t=chunk.t, y=chunk.y, q=chunk.q, stats=stats, solver='rodas4',
                      t_first_stop=session.t_first_upper_stop)
