"""A rig's samples as they arrive on separate topics, joined into the tracker's blocks
(pure: numpy only).

The pressure's header stamps are the time base: t [s] counts from the first pressure
stamp taken. The flow (std_msgs/Float64 on /dyno/flow_rate) carries no stamp: each flow
sample is timed by the newest pressure stamp received before it (a flow before any
pressure, by the first pressure stamp), so its timing is only as good as the order in
which the two topics arrive. The flow and, where it comes, the lift are interpolated
linearly onto the pressure's stamps, and a pressure sample is taken once the flow and
(in use) the lift reach past it; where no flow has come for `hold_s` of pressure stamps
(the flow stopped), the last flow is held. Whether the lift is used is decided once,
when the first `decide_s` of pressure samples are there: used if a lift sample has come
by then. A pressure sample stamped no later than one already taken is dropped and
counted; the samples missing in the stamps' gaps are counted as lost.
"""

from __future__ import annotations

import numpy as np


def _interp(at: np.ndarray, ns: list[int], values: list[float]) -> np.ndarray:
    """values (at whole-ns stamps ns) linearly at the stamps `at`, computed relative to
    at[0] (float ns since 1970 keep only 256 ns)."""
    ref = int(at[0])
    return np.interp((at - ref).astype(float),
                     (np.asarray(ns, dtype=np.int64) - ref).astype(float), values)


class StreamJoiner:
    """Pressure, flow and lift samples in, (t [s], q [m³/s], p [Pa], x [m] or None)
    blocks out (see the module docstring)."""

    def __init__(self, decide_s: float = 0.05, hold_s: float = 0.05) -> None:
        self.decide_s = decide_s
        self.hold_s = hold_s
        self.origin_ns: int | None = None      #: the first pressure stamp taken [ns]
        self.use_lift: bool | None = None      #: decided with the first block
        self.received = {'q': 0, 'p': 0, 'x': 0}   #: messages received per signal
        self.dropped_late = 0                  #: pressure samples not after the last taken
        self.lost = 0                          #: pressure samples missing in the stamps' gaps
        self._dt_ns: float | None = None       # the pressure's sample interval [ns]
        self._p: list[tuple[int, float]] = []
        self._q: list[tuple[int, float]] = []
        self._x: list[tuple[int, float]] = []
        self._early_q: float | None = None     # a flow before any pressure
        self._newest_p: int | None = None
        self._last_ns: int | None = None

    def add_flow(self, q: float) -> None:
        """A flow sample [m³/s], timed by the newest pressure stamp so far."""
        self.received['q'] += 1
        if self._newest_p is None:
            self._early_q = float(q)
        else:
            self._q.append((self._newest_p, float(q)))

    def add_pressure(self, stamp_ns: int, p: float) -> None:
        """A pressure sample [Pa] stamped stamp_ns [ns]."""
        self.received['p'] += 1
        stamp_ns = int(stamp_ns)
        if self._newest_p is None and self._early_q is not None:
            self._q.append((stamp_ns, self._early_q))
        self._newest_p = stamp_ns if self._newest_p is None else max(self._newest_p, stamp_ns)
        self._p.append((stamp_ns, float(p)))

    def add_lift(self, stamp_ns: int, x: float) -> None:
        """A lift sample [m] stamped stamp_ns [ns]."""
        self.received['x'] += 1
        self._x.append((int(stamp_ns), float(x)))

    def take(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None] | None:
        """The samples ready now, in stamp order (those the flow and the lift in use
        reach), or None."""
        if not self._p or not self._q:
            return None
        self._p.sort()
        if self.use_lift is None:
            if (self._p[-1][0] - self._p[0][0]) * 1e-9 < self.decide_s:
                return None
            self.use_lift = bool(self._x)
        if self._last_ns is not None:
            fresh = [r for r in self._p if r[0] > self._last_ns]
            self.dropped_late += len(self._p) - len(fresh)
            self._p = fresh
        self._q.sort()
        rows = self._p
        if (self._p[-1][0] - self._q[-1][0]) * 1e-9 < self.hold_s:   # the flow to come
            rows = [r for r in rows if r[0] <= self._q[-1][0]]
        if self.use_lift:
            if not self._x:
                return None
            self._x.sort()
            rows = [r for r in rows if r[0] <= self._x[-1][0]]
        if not rows:
            return None
        self._p = self._p[len(rows):]
        at = np.array([r[0] for r in rows], dtype=np.int64)
        q = _interp(at, [s[0] for s in self._q], [s[1] for s in self._q])
        self._q = self._q[self._keep(self._q, rows[-1][0]):]
        x = None
        if self.use_lift:
            x = _interp(at, [s[0] for s in self._x], [s[1] for s in self._x])
            self._x = self._x[self._keep(self._x, rows[-1][0]):]
        self._count_gaps(at)
        if self.origin_ns is None:
            self.origin_ns = rows[0][0]
        self._last_ns = rows[-1][0]
        return (at - self.origin_ns) * 1e-9, q, np.array([r[1] for r in rows]), x

    def _count_gaps(self, at: np.ndarray) -> None:
        """Samples missing between the stamps taken (gaps over 1.5 intervals; the
        interval is the median of the first block's)."""
        stamps = at if self._last_ns is None else np.concatenate([[self._last_ns], at])
        steps = np.diff(stamps).astype(float)
        if steps.size == 0:
            return
        if self._dt_ns is None:
            self._dt_ns = float(np.median(steps))
        if self._dt_ns > 0:
            gaps = steps[steps > 1.5 * self._dt_ns]
            self.lost += int(np.sum(np.round(gaps / self._dt_ns) - 1))

    @staticmethod
    def _keep(samples: list[tuple[int, float]], last_ns: int) -> int:
        """The index from which samples are still needed after last_ns (one before)."""
        ns = np.array([s[0] for s in samples], dtype=np.int64)
        return max(0, int(np.searchsorted(ns, last_ns, side='right')) - 1)
