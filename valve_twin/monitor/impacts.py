"""Impacts at the stops, counted with a Schmitt trigger on the lift (pure, streaming).

An impact starts when x comes within `contact_band` (fraction of the stroke) of a stop;
the next one at that stop counts only after x has left `release_band` (a larger band),
so the ~600 kHz contact ringing and sampling noise never count twice.
"""

from __future__ import annotations

import numpy as np


def _hysteresis(enter: np.ndarray, leave: np.ndarray, in_contact: bool) -> tuple[np.ndarray,
                                                                                  bool]:
    """Indices where the contact state switches on, and the state after the block."""
    code = np.where(enter, 1, np.where(leave, 0, -1))
    idx = np.where(code >= 0, np.arange(code.size), -1)
    last = np.maximum.accumulate(idx) if idx.size else idx
    state = np.where(last >= 0, code[np.maximum(last, 0)], int(in_contact)).astype(bool)
    previous = np.concatenate([[in_contact], state[:-1]])
    onsets = np.flatnonzero(state & ~previous)
    return onsets, bool(state[-1]) if state.size else in_contact


class ImpactCounter:
    """Streaming impact detector at the seat (x_1) and the upper stop (x_2) [m]."""

    def __init__(self, x_1: float, x_2: float, contact_band: float, release_band: float):
        stroke = x_2 - x_1
        if not stroke > 0:
            raise ValueError(f'the stroke x_2 - x_1 = {stroke} m must be positive')
        self._seat = (x_1 + contact_band * stroke, x_1 + release_band * stroke)
        self._top = (x_2 - contact_band * stroke, x_2 - release_band * stroke)
        self._on_seat = True            # the valve starts seated
        self._on_top = False
        self.total = 0

    def push(self, t: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Process samples (t [s], x [m]); returns the times of the impacts found [s].

        The first seating of a valve that starts on its seat is not an impact.
        """
        t = np.asarray(t, dtype=np.float64)
        x = np.asarray(x, dtype=np.float64)
        seat, self._on_seat = _hysteresis(x <= self._seat[0], x >= self._seat[1],
                                          self._on_seat)
        top, self._on_top = _hysteresis(x >= self._top[0], x <= self._top[1], self._on_top)
        times = np.sort(np.concatenate([t[seat], t[top]]))
        self.total += times.size
        return times
