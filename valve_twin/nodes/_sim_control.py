"""Pure helpers of the sim node's control services and diagnostics (no rclpy).

`HeldLevel` keeps a diagnostic level that says the current state: a cause raises it and
it falls back to OK once the cause has not recurred for `hold_s` of wall time.
`reset_state` checks the state a reset puts the valve in. `step_target` puts the end of a
step on the output grid.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from valve_twin.core.params import CheckedFields, param_field

CONTROL = "choice: the sim's control services (docs/topics.md)"


@dataclasses.dataclass(frozen=True)
class SimControl(CheckedFields):
    """The sim's parameters for its step and reset_to_state services (read at each call)."""

    step_duration: float = param_field(
        0.01, 's', '', CONTROL, 'sim time one ~/step call advances (rounded to whole output '
        'samples)', min=0.0, max=3600.0, min_open=True)
    reset_x: float = param_field(0.0, 'm', '', CONTROL, 'lift ~/reset_to_state puts the '
                                 'valve at', min=-1.0, max=1.0)
    reset_v: float = param_field(0.0, 'm/s', '', CONTROL, 'velocity ~/reset_to_state gives '
                                 'the valve', min=-1e3, max=1e3)
    reset_p: float = param_field(0.0, 'Pa', '', CONTROL, 'pressure ~/reset_to_state puts the '
                                 'valve at', min=0.0, max=1e9)


OK, WARN, ERROR = 0, 1, 2
"""Levels, as diagnostic_msgs/DiagnosticStatus numbers them."""

HOLD_S = 5.0
"""[s] wall: a WARN or ERROR stays this long after the last occurrence of its cause (a
rejected command, an overrun, an integrator failure that reset the state), then the
sim's status goes back to OK."""


class HeldLevel:
    """The highest level among the causes seen within the last hold_s [s] of wall time."""

    def __init__(self, hold_s: float = HOLD_S) -> None:
        self.hold_s = hold_s
        self._causes: dict[str, tuple[float, int, str]] = {}   # cause: (wall, level, msg)

    def note(self, cause: str, level: int, message: str, now: float) -> None:
        """The cause occurred at wall time now [s]: level and message until now + hold_s."""
        self._causes[cause] = (now, level, message)

    def current(self, now: float) -> tuple[int, str] | None:
        """(level, message) of the worst cause still held at now [s] (the newest of equal
        levels), or None: every cause is older than hold_s."""
        held = [(level, wall, message) for wall, level, message in self._causes.values()
                if now - wall < self.hold_s]
        if not held:
            return None
        level, _, message = max(held)
        return level, message


def reset_state(x: float, v: float, p: float, lift_min: float,
                lift_max: float) -> np.ndarray:
    """The valve state (x [m], v [m/s], p [Pa]) a reset starts from; ValueError with the
    reason when a value is not finite, x lies outside the stops or p is negative."""
    y = np.array([x, v, p], dtype=np.float64)
    if not np.isfinite(y).all():
        raise ValueError(f'reset state x = {x:g} m, v = {v:g} m/s, p = {p:g} Pa is not finite')
    if not lift_min <= x <= lift_max:
        raise ValueError(f'reset_x = {x:g} m lies outside the stops [{lift_min:g}, '
                         f'{lift_max:g}] m')
    if p < 0.0:
        raise ValueError(f'reset_p = {p:g} Pa is negative')
    return y


def step_target(t_now: float, duration: float, rate_hz: float) -> float:
    """End [s] of a step of duration [s] from the sample at t_now [s]: the duration rounded
    to whole output samples, at least one; ValueError for a duration that is not positive."""
    if not (duration > 0.0 and math.isfinite(duration)):
        raise ValueError(f'step_duration = {duration:g} s must be positive and finite')
    return t_now + max(1, round(duration * rate_hz)) / rate_hz
