"""Time-stamped flow commands merged into one flow input the integrator follows (pure).

The dyno samples its profile at its own rate in sim time and sends the samples ahead of
time, as blocks of (t [s], q [m^3/s]). `CommandTable` keeps the samples from just before
the last emitted output sample on; a newer block replaces the table from its first time
on (a profile changed live overrides what was sent ahead). `spec()` is the piecewise
linear flow through the samples (`flow_input.table_flow`), held at its ends: held beyond
the last sample is what the sim does when commands stop coming, and `starved_s` says
for how long that happened.
"""

from __future__ import annotations

import math

import numpy as np

from valve_twin.core.flow_input import table_flow

MAX_AHEAD_S = 60.0
"""[s] a block that starts further than this ahead of the sim's time is on another clock
(a dyno on wall time, say), not a command for this run."""


class CommandTable:
    """The flow samples the sim follows, from the latest command blocks."""

    def __init__(self) -> None:
        self.t = np.empty(0)
        self.q = np.empty(0)
        self.blocks = 0
        self.starved_s = 0.0            #: sim time integrated beyond the last sample [s]
        self._covered_until = -math.inf  # sim time already counted for starvation

    @property
    def active(self) -> bool:
        return self.t.size > 0

    @property
    def end(self) -> float:
        """Time of the last sample [s] (-inf when empty)."""
        return float(self.t[-1]) if self.t.size else -math.inf

    def check(self, block: np.ndarray, t_now: float) -> str | None:
        """Why block (n, 2) cannot be merged at sim time t_now [s]; None when it can."""
        if block.ndim != 2 or block.shape[1] != 2 or block.shape[0] == 0:
            return f'flow command block of shape {block.shape} is not (n, 2) rows of t, q'
        t, q = block[:, 0], block[:, 1]
        if not np.isfinite(t).all() or np.any(np.diff(t) <= 0):
            return 'flow command block times [s] are not finite and increasing'
        bad = np.flatnonzero(~np.isfinite(q))
        if bad.size:
            return f'flow command {q[bad[0]]} m^3/s at t = {t[bad[0]]:.6g} s is not finite'
        if t[0] > t_now + MAX_AHEAD_S:
            return (f'flow command block at t = {t[0]:.6g} s lies more than {MAX_AHEAD_S:g} s '
                    f'ahead of the sim (t = {t_now:.6g} s): is its sender on sim time?')
        return None

    def merge(self, block: np.ndarray, t_keep: float) -> None:
        """Add a checked block (n, 2); forget samples before t_keep [s] but one."""
        keep = self.t < block[0, 0]
        t = np.concatenate([self.t[keep], block[:, 0]])
        q = np.concatenate([self.q[keep], block[:, 1]])
        first = max(int(np.searchsorted(t, t_keep, side='right')) - 1, 0)
        self.t, self.q = t[first:], q[first:]
        self.blocks += 1

    def clear(self) -> None:
        """Forget the samples (a plain command now sets the flow)."""
        self.t = np.empty(0)
        self.q = np.empty(0)

    def spec(self) -> np.ndarray:
        """The flow input through the samples (linear between, held beyond the ends)."""
        return table_flow(self.t, self.q)

    def note_advance(self, t_from: float, t_to: float) -> float:
        """Count the part of (t_from, t_to] [s] beyond the last sample; returns it [s]."""
        if not self.active:
            return 0.0
        start = max(t_from, self.end, self._covered_until)
        self._covered_until = max(self._covered_until, t_to)
        gap = max(0.0, t_to - start)
        self.starved_s += gap
        return gap
