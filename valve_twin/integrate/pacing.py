"""Lock simulated time to the wall clock times a real-time factor (pure; time passed in).

`Pacer.target(wall_now)` says how far the simulation should have advanced at a wall
time [s]; `record(sim_advanced, wall_spent)` keeps the achieved real-time factor. When
the simulation falls behind by more than `max_lag` [s of sim time] the pacer counts an
overrun and re-bases instead of bursting to catch up.
"""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass
class Pacer:
    """Sim-time targets for a real-time factor rtf (rtf = 0: as fast as possible)."""

    rtf: float
    t_sim0: float
    wall0: float
    max_lag: float
    overruns: int = 0

    def target(self, wall_now: float, t_sim_now: float, fast_span: float) -> float:
        """Sim time [s] to reach now; with rtf = 0, t_sim_now + fast_span."""
        if self.rtf <= 0.0:
            return t_sim_now + fast_span
        target = self.t_sim0 + self.rtf * (wall_now - self.wall0)
        if target - t_sim_now > self.max_lag:
            self.overruns += 1
            self.rebase(t_sim_now + self.max_lag, wall_now)
            target = t_sim_now + self.max_lag
        return target

    def rebase(self, t_sim: float, wall_now: float, rtf: float | None = None) -> None:
        """Restart the lock from (t_sim, wall_now), optionally with a new rtf."""
        self.t_sim0, self.wall0 = t_sim, wall_now
        if rtf is not None:
            self.rtf = rtf
