"""The predictive chatter warning: the twin run ahead of the stream (pure: no ROS).

Every `forecast_period` of sim time, `Forecaster.push(block)` takes the last telemetry
sample as the valve's state (x [m], v [m/s], p [Pa] at t [s]) and integrates the model
from it `forecast_horizon` ahead over the flow the dyno has announced (its look-ahead
blocks, `offer_commands`; without them, the last measured flow held). If the forecast
lift shows sustained oscillation (`onset.sustained_onset`: the alarm's own high-pass,
amplitude and sustain thresholds, kept for `forecast_persist`), a warning is raised with
the predicted onset time; a later forecast without it clears the warning. The forecast
is integrated in pieces and stops at the first sustained oscillation; while the
measured state follows the forecast (a quiet valve), the forecast is only extended by a
period each period, so it costs about what the sim's own integration does.

It sees what the model sees: a crossing of a Hopf point, and a start-up into the
chattering basin of a bistable (heavy) poppet, which no equilibrium margin shows. While
the reactive alarm is up (`hold`), no forecast runs: chatter is there already.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from valve_twin.contract import P, Q, T, X
from valve_twin.core.command_table import CommandTable
from valve_twin.core.flow_input import constant_flow
from valve_twin.core.model import ValveModel
from valve_twin.integrate.session import advance, default_atol, ValveSession
from valve_twin.monitor.config import MonitorConfig
from valve_twin.monitor.onset import ONSET_WINDOW, sustained_onset

PIECE_S = 0.01          #: [s] sim time integrated between two looks at the forecast
AGREE_RTOL = 1e-4       #: a kept forecast agrees with the measured state to this ...
AGREE_ATOL_FACTOR = 100.0   #: ... and this many integrator atol (x [m], v [m/s], p [Pa])


@dataclasses.dataclass(frozen=True)
class WarningEvent:
    """A change of the warning: at sim time t [s] (the state the forecast started from),
    active or not; onset_t [s] the predicted onset (nan when cleared)."""

    t: float
    active: bool
    onset_t: float


@dataclasses.dataclass
class ForecastStats:
    """Counts and cost: forecasts run, CPU seconds in them, the last one's [s]."""

    runs: int = 0
    restarts: int = 0           #: forecasts started anew from the measured state
    failed: int = 0
    cpu_s: float = 0.0
    last_cpu_s: float = math.nan


class Forecaster:
    """Runs the valve model ahead of the telemetry stream and warns of chatter."""

    def __init__(self, model: ValveModel, config: MonitorConfig, rate_hz: float,
                 stats: ForecastStats | None = None) -> None:
        """stats: counts to add to (a node's over its forecasters); new ones if None."""
        self.model = model
        self.config = config
        self.rate_hz = float(rate_hz)
        self.commands = CommandTable()
        self.active = False
        self.onset_t = math.nan
        self.next_t = -math.inf
        self.events: list[WarningEvent] = []
        self.stats = ForecastStats() if stats is None else stats
        p = model.params
        self.stroke = p.lift_max - p.lift_min
        self._session: ValveSession | None = None
        self._t = np.empty(0)                 # the kept forecast: t [s], (x, v, p)
        self._y = np.empty((0, 3))
        self._fresh_commands = False
        self._agree_atol = AGREE_ATOL_FACTOR * default_atol(1e-6)

    @property
    def enabled(self) -> bool:
        return self.config.forecast_horizon > 0

    def offer_commands(self, block: np.ndarray, t_now: float) -> str | None:
        """Take a dyno block (n, 2) of (t [s], q [m³/s]); why not, or None when taken."""
        problem = self.commands.check(block, t_now)
        if problem is None:
            self.commands.merge(block, t_now)
            self._fresh_commands = True
        return problem

    def push(self, block: np.ndarray, hold: bool = False) -> list[WarningEvent]:
        """Telemetry rows (t, x, v, p, q); the warning's changes (a forecast each period,
        none while hold: the reactive alarm is up)."""
        if not self.enabled or block.shape[0] == 0:
            return []
        t_now = float(block[-1, T])
        if hold:
            self._session = None                   # chatter: the next forecast starts anew
            return []
        if t_now < self.next_t:
            return []
        self.next_t = t_now + self.config.forecast_period - 0.5 / self.rate_hz   # (a block
        # of exactly one period may end a rounding error short of it)
        onset = self.forecast(t_now, block[-1, X:P + 1], float(block[-1, Q]))
        events = []
        if (onset is not None) != self.active:
            self.active = onset is not None
            events.append(WarningEvent(t_now, self.active,
                                       onset if onset is not None else math.nan))
        self.onset_t = onset if onset is not None else math.nan
        self.events += events
        return events

    def forecast(self, t_now: float, y_now: np.ndarray, q_now: float) -> float | None:
        """The predicted onset [s] of sustained oscillation within the horizon from state
        y_now at t_now [s]; None if the forecast stays quiet (or the integration fails).

        The forecast made a period ago is kept and only extended while its state at t_now
        agrees with the measured one (a quiet valve: one period's integration a period);
        otherwise, or after new commands, it starts again from the measured state."""
        cfg = self.config
        cpu0 = time.thread_time()
        y_now = np.asarray(y_now, dtype=float)
        try:
            if not self._continues(t_now, y_now):
                spec = self.commands.spec() if self.commands.active and \
                    self.commands.end > t_now else constant_flow(q_now)
                self._session = ValveSession(self.model, spec, y0=y_now, t0=t_now,
                                             rate_hz=self.rate_hz)
                self._t, self._y = np.array([t_now]), y_now[None, :].copy()
                self._session.skip_first_sample()
                self._fresh_commands = False
                self.stats.restarts += 1
            onset = self._extend(t_now + cfg.forecast_horizon)
        except (ValueError, ArithmeticError, RuntimeError):
            self.stats.failed += 1
            self._session = None
            onset = None
        cpu = time.thread_time() - cpu0
        self.stats.runs += 1
        self.stats.cpu_s += cpu
        self.stats.last_cpu_s = cpu
        return onset

    def _continues(self, t_now: float, y_now: np.ndarray) -> bool:
        """Whether the kept forecast passes through the measured state at t_now (then
        trimmed to start there)."""
        if self._session is None or self._fresh_commands:
            return False
        k = int(np.searchsorted(self._t, t_now - 0.5 / self.rate_hz))
        if k >= self._t.size or abs(self._t[k] - t_now) > 0.5 / self.rate_hz or \
                not np.all(np.abs(self._y[k] - y_now) <= AGREE_RTOL * np.abs(y_now) +
                           self._agree_atol):
            return False
        self._t, self._y = self._t[k:], self._y[k:]
        return True

    def _extend(self, t_end: float) -> float | None:
        """Integrate the kept forecast on to t_end [s] in pieces, looking for sustained
        oscillation after each piece whose end moves (a quiet end cannot be one)."""
        cfg = self.config
        level = cfg.amplitude_on * self.stroke
        tail = max(int(round(ONSET_WINDOW * self.rate_hz)), 2)
        onset = None
        last = t_end - 0.5 / self.rate_hz         # the grid's last sample at or before t_end
        while True:                                # (a kept forecast's grid may lie up to half
            ended = self._session.t_emitted >= last    # a sample off the telemetry's)
            if not ended:
                chunk = advance(self._session, min(self._session.t_emitted + PIECE_S, t_end),
                                throw=True)
                self._t = np.concatenate([self._t, chunk.t])
                self._y = np.concatenate([self._y, chunk.y])
                ended = chunk.t.size == 0 or self._session.t_emitted >= last
            end = self._y[-tail:, 0]
            if end.size >= 3 and np.ptp(end - np.polyval(np.polyfit(
                    np.arange(end.size), end, 2), np.arange(end.size))) >= 0.5 * level:
                onset = sustained_onset(self._t, self._y[:, 0], self.stroke,
                                        cfg.amplitude_on, cfg.highpass_hz,
                                        cfg.forecast_persist, cfg.sustain_ratio)
            if onset is not None or ended:
                return onset
