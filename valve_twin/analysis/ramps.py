"""Brute-force bifurcation diagrams: lift extrema against flow on slow flow ramps.

The module itself is pure (numpy); `flow_ramp` and `RampRun` import the compiled
integrator (`valve_twin.integrate.session`) when called. Units: flow q [m^3/s] (the
functions that say so take L/min), lift x [m], time t [s].

A run holds the flow at its start value for `hold` s, then ramps it linearly to its end
value over `duration` s. The diagram is every lift maximum and minimum of the ramp (an
extremum counts only where the lift has moved by more than EXTREMUM_SWING of the stroke
since the previous one, so the contact ringing of a pinned poppet is not an oscillation)
with the flow at its time, and the lift envelope (lowest, highest lift) over WINDOWS
consecutive windows of the ramp. A rising and a falling ramp over the same range differ
where two attractors coexist (the heavy poppet's chatter beside its pinned equilibrium).
Near a Hopf point a ramp also lags the static bifurcation without any bistability: where
the equilibrium gains stability the cycle needs time to decay (a lag that shrinks with the
ramp rate), and where it loses stability a ramp that arrives on the equilibrium stays
near it long after (a delayed loss of stability: the perturbation must regrow from as
small as it had decayed), so a falling ramp shows a supercritical Hopf onset late or not
at all. Compare two rates, and the constant-flow attractors (`analysis.floquet`), before
calling a difference hysteresis.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from valve_twin.core.flow_input import table_flow
from valve_twin.core.model import lpm_to_si, si_to_lpm, ValveModel

EXTREMUM_SWING = 1e-3
"""An extremum counts when the lift moved more than this fraction of the stroke since the
previous counted one."""
WINDOWS = 200
"""Windows of the ramp over which the lift envelope is taken."""
OSCILLATING = 0.01
"""Envelope height, fraction of the stroke, above which a window oscillates (the sustained
amplitude of `studies.case_metrics`)."""
MIN_MAXIMA = 2
"""Counted lift maxima a window needs to count as oscillating."""
RAMP_RATE_HZ = 200_000.0
"""[Hz] sample rate of a ramp run."""


@dataclasses.dataclass(frozen=True)
class RampDiagram:
    """Lift extrema and envelope along one flow ramp.

    q_start, q_end: the ramp's flows [m^3/s]; hold, duration [s]; q_max, x_max: flow
    [m^3/s] and lift [m] at each counted lift maximum on the ramp (the hold excluded);
    q_min, x_min: the same for minima; q_window (WINDOWS,): mid-window flow [m^3/s];
    x_low, x_high (WINDOWS,): the lowest and highest lift in each window [m]; swing
    (WINDOWS,): the lift's peak-to-peak about its linear trend in each window [m];
    maxima (WINDOWS,): counted lift maxima in each window; stroke [m].
    """

    q_start: float
    q_end: float
    hold: float
    duration: float
    q_max: np.ndarray
    x_max: np.ndarray
    q_min: np.ndarray
    x_min: np.ndarray
    q_window: np.ndarray
    x_low: np.ndarray
    x_high: np.ndarray
    swing: np.ndarray
    maxima: np.ndarray
    stroke: float

    @property
    def rising(self) -> bool:
        return self.q_end > self.q_start

    @property
    def oscillating(self) -> np.ndarray:
        """Per window: the detrended swing exceeds OSCILLATING of the stroke and the lift
        has at least MIN_MAXIMA counted maxima there (a kink, such as the arrival at a
        stop, swings about a linear trend without oscillating)."""
        return (self.swing > OSCILLATING * self.stroke) & (self.maxima >= MIN_MAXIMA)

    def oscillating_range(self) -> tuple[float, float] | None:
        """(lowest, highest) mid-window flow [m^3/s] of the oscillating windows, or None."""
        q = self.q_window[self.oscillating]
        return (float(q.min()), float(q.max())) if q.size else None


def counted_extrema(t: np.ndarray, x: np.ndarray, swing: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Lift maxima and minima of samples (t [s], x [m]) that each differ from the previous
    counted extremum by more than swing [m]: (t_max, x_max, t_min, x_min)."""
    dx = np.diff(x)
    sign = np.sign(dx)
    nz = np.flatnonzero(sign)
    if nz.size < 2:
        empty = np.empty(0)
        return empty, empty, empty, empty
    turns = nz[1:][sign[nz[1:]] != sign[nz[:-1]]]      # first sample after a turn
    t_max, x_max, t_min, x_min = [], [], [], []
    last = x[0]
    last_kind = 0
    for i in turns:
        kind = 1 if sign[i] < 0 else -1                 # falling after: x[i] is a maximum
        xi = x[i]
        if kind == last_kind:                           # same kind again: keep the extreme
            if (kind == 1 and xi > last) or (kind == -1 and xi < last):
                (x_max if kind == 1 else x_min)[-1] = xi
                (t_max if kind == 1 else t_min)[-1] = t[i]
                last = xi
            continue
        if abs(xi - last) > swing:
            (x_max if kind == 1 else x_min).append(xi)
            (t_max if kind == 1 else t_min).append(t[i])
            last, last_kind = xi, kind
    return np.array(t_max), np.array(x_max), np.array(t_min), np.array(x_min)


def window_swing(t: np.ndarray, x: np.ndarray, index: np.ndarray, windows: int
                 ) -> np.ndarray:
    """Peak-to-peak [m] of the lift about its linear trend in each window (index: each
    sample's window), so that the equilibrium's drift along the ramp does not count."""
    out = np.full(windows, np.nan)
    bounds = np.searchsorted(index, np.arange(windows + 1))
    for w in range(windows):
        tw, xw = t[bounds[w]:bounds[w + 1]], x[bounds[w]:bounds[w + 1]]
        if xw.size < 3:
            continue
        slope, offset = np.polyfit(tw - tw[0], xw, 1)
        out[w] = float(np.ptp(xw - (offset + slope * (tw - tw[0]))))
    return out


def ramp_flow_spec(q_start: float, q_end: float, hold: float, duration: float) -> np.ndarray:
    """The flow input: q_start [m^3/s] for hold [s], then linear to q_end over duration [s]."""
    if hold > 0:
        return table_flow([0.0, hold, hold + duration], [q_start, q_start, q_end])
    return table_flow([0.0, duration], [q_start, q_end])


class RampRun:
    """One flow ramp integrated a piece at a time (`step`, within a CPU budget), so that a
    node can run it between its callbacks; the diagram when done. `flow_ramp` runs one
    through at once."""

    PIECE_S = 0.01             #: [s] sim time integrated between two looks at the clock

    def __init__(self, model: ValveModel, q_start: float, q_end: float, duration: float, *,
                 y0=(0.0, 0.0, 0.0), hold: float = 0.0, rtol: float = 1e-6,
                 rate_hz: float = RAMP_RATE_HZ, windows: int = WINDOWS) -> None:
        from valve_twin.integrate.session import ValveSession
        if not (duration > 0 and hold >= 0):
            raise ValueError(f'duration = {duration} s must be positive and hold = {hold} s '
                             '>= 0')
        self.model, self.q_start, self.q_end = model, float(q_start), float(q_end)
        self.duration, self.hold, self.windows = float(duration), float(hold), windows
        self.session = ValveSession(model, ramp_flow_spec(q_start, q_end, hold, duration),
                                    y0=tuple(y0), rate_hz=rate_hz, rtol=rtol)
        self._t: list[np.ndarray] = []
        self._x: list[np.ndarray] = []
        self.diagram: RampDiagram | None = None

    def step(self, budget_s: float) -> RampDiagram | None:
        """Integrate for about budget_s [s] of CPU (at least one piece); the diagram when
        the ramp's end is reached, else None."""
        import time

        from valve_twin.integrate.session import advance
        t0 = time.process_time()
        end = self.hold + self.duration
        while self.diagram is None:
            chunk = advance(self.session, min(self.session.t_emitted + self.PIECE_S, end),
                            throw=True)
            self._t.append(chunk.t)
            self._x.append(chunk.y[:, 0])
            if self.session.t_emitted >= end - 1e-12:
                self.diagram = ramp_diagram(np.concatenate(self._t), np.concatenate(self._x),
                                            self.q_start, self.q_end, self.hold,
                                            self.duration, self.model.params.stroke,
                                            self.windows)
            elif time.process_time() - t0 >= budget_s:
                break
        return self.diagram


def flow_ramp(model: ValveModel, q_start: float, q_end: float, duration: float, *,
              y0=(0.0, 0.0, 0.0), hold: float = 0.0, rtol: float = 1e-6,
              rate_hz: float = RAMP_RATE_HZ, windows: int = WINDOWS) -> RampDiagram:
    """Simulate a ramp from q_start to q_end [m^3/s] over duration [s] after hold [s] at
    q_start, from y0 (x [m], v [m/s], p [Pa]); its lift extrema and envelope."""
    from valve_twin.integrate.session import warm_up
    warm_up()
    return RampRun(model, q_start, q_end, duration, y0=y0, hold=hold, rtol=rtol,
                   rate_hz=rate_hz, windows=windows).step(float('inf'))


def ramp_diagram(t: np.ndarray, x: np.ndarray, q_start: float, q_end: float, hold: float,
                 duration: float, stroke: float, windows: int = WINDOWS) -> RampDiagram:
    """The diagram of a ramp's lift samples (t [s] from its start, x [m])."""
    on_ramp = t >= hold
    t, x = t[on_ramp], x[on_ramp]

    def q_at(times):
        return q_start + (q_end - q_start) * (np.asarray(times) - hold) / duration

    t_hi, x_hi, t_lo, x_lo = counted_extrema(t, x, EXTREMUM_SWING * stroke)
    edges = np.linspace(hold, hold + duration, windows + 1)
    index = np.clip(np.searchsorted(edges, t, side='right') - 1, 0, windows - 1)
    low = np.full(windows, np.nan)
    high = np.full(windows, np.nan)
    np.fmin.at(low, index, x)
    np.fmax.at(high, index, x)
    swing = window_swing(t, x, index, windows)
    maxima = np.bincount(np.clip(np.searchsorted(edges, t_hi, side='right') - 1, 0,
                                 windows - 1), minlength=windows)
    return RampDiagram(q_start=float(q_start), q_end=float(q_end), hold=float(hold),
                       duration=float(duration), q_max=q_at(t_hi), x_max=x_hi,
                       q_min=q_at(t_lo), x_min=x_lo,
                       q_window=q_at(0.5 * (edges[:-1] + edges[1:])), x_low=low,
                       x_high=high, swing=swing, maxima=maxima, stroke=stroke)


def hysteresis_loop(model: ValveModel, q_lo_lpm: float, q_hi_lpm: float, duration: float, *,
                    y_low=None, y_high=(0.0, 0.0, 0.0), hold: float = 0.05,
                    **kwargs) -> tuple[RampDiagram, RampDiagram]:
    """A rising ramp q_lo -> q_hi [L/min] and a falling one q_hi -> q_lo, each over
    duration [s] after hold [s] at its start flow.

    The rising ramp starts from y_low (default: the stable equilibrium at q_lo, see
    `analysis.bifurcation.equilibrium_branch`), the falling one from y_high (default: rest,
    the paper's step, which is what puts a heavy poppet on its chatter cycle).
    Returns (rising, falling).
    """
    q_lo, q_hi = lpm_to_si(q_lo_lpm), lpm_to_si(q_hi_lpm)
    if y_low is None:
        from valve_twin.analysis.bifurcation import equilibrium_branch
        y_low = equilibrium_branch(model.params, [q_lo]).y(0)
    up = flow_ramp(model, q_lo, q_hi, duration, y0=y_low, hold=hold, **kwargs)
    down = flow_ramp(model, q_hi, q_lo, duration, y0=y_high, hold=hold, **kwargs)
    return up, down


def bistable_range(up: RampDiagram, down: RampDiagram) -> tuple[float, float] | None:
    """The flows [L/min] where one ramp oscillates and the other does not: (lowest,
    highest) mid-window flow of such windows that have such a neighbour (a lone window,
    e.g. a rebound on arriving at a stop, does not count), or None where the two agree
    everywhere. Both ramps must cover the same flows with the same number
    of windows."""
    if up.q_window.size != down.q_window.size:
        raise ValueError('the two ramps have different numbers of windows')
    order = np.argsort(down.q_window)
    osc_down = down.oscillating[order]
    q_down = down.q_window[order]
    osc_up = np.interp(q_down, up.q_window, up.oscillating.astype(float)) > 0.5
    differ = osc_up != osc_down
    if not differ.any():
        return None
    paired = differ & (np.append(differ[1:], False) | np.insert(differ[:-1], 0, False))
    if not paired.any():
        return None
    q = q_down[paired]
    return float(si_to_lpm(q.min())), float(si_to_lpm(q.max()))
