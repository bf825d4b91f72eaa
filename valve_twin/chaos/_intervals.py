"""Drive a `TangentFlow` through renormalisation intervals in batches (shared by the indicators).

Pure module. Collects per-interval records, keeps those after the transient, and reports
progress per batch.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from valve_twin.integrate.tangent_flow import TangentFlow

BATCH = 2000
"""Intervals per compiled call (progress is reported between calls)."""


@dataclasses.dataclass(frozen=True)
class IntervalRecord:
    """Intervals after the transient: end (m,) since the end of the transient, duration
    (m,), logs (m, k), trace (m,) of int tr J since the end of the transient, sali (m,),
    and the state samples over the whole run."""

    end: np.ndarray
    duration: np.ndarray
    logs: np.ndarray
    trace: np.ndarray
    sali: np.ndarray
    samples_t: np.ndarray
    samples_y: np.ndarray
    steps: int


def run_renormalised(flow: TangentFlow, t0: float, t_transient: float, t_total: float,
                     renorm_dt: float, mode: int, *, stop: Callable | None = None,
                     progress: Callable[[float], None] | None = None) -> IntervalRecord:
    """Renormalise every renorm_dt from t0 to t0 + t_transient + t_total.

    stop(end, sali) -> bool: end the run early after a batch (end: times reached, sali:
    values, of the batch's intervals).
    """
    if not (t_total > 0 and renorm_dt > 0 and t_transient >= 0):
        raise ValueError('t_total and renorm_dt must be positive and t_transient >= 0 '
                         f'(got {t_total}, {renorm_dt}, {t_transient})')
    if renorm_dt > t_total:
        raise ValueError(f'renorm_dt = {renorm_dt} exceeds t_total = {t_total}')
    t_start = t0 + t_transient
    t_end = t_start + t_total
    count = math.ceil((t_end - t0) / renorm_dt - 1e-9)
    targets = np.minimum(t0 + renorm_dt * np.arange(1, count + 1), t_end)
    parts = []
    for first in range(0, count, BATCH):
        part = flow.run(targets[first:first + BATCH], mode)
        parts.append(part)
        if progress is not None:
            progress(flow.t)
        if stop is not None and stop(part.end, part.sali):
            break
    end = np.concatenate([p.end for p in parts])
    logs = np.concatenate([p.logs for p in parts])
    trace = np.concatenate([p.trace for p in parts])
    sal = np.concatenate([p.sali for p in parts])
    keep = end >= t_start
    first = int(np.argmax(keep)) if keep.any() else end.size
    if end.size == 0 or (t_transient > 0.0 and (first >= end.size - 1
                                                 or not (end[first + 1:] > end[first]).any())):
        raise ValueError('t_total is shorter than one renormalisation interval')
    duration = np.diff(np.concatenate([[t0], end]))
    index = np.arange(end.size)
    if first == 0 and t_transient == 0.0:           # no transient: count from t0
        t_ref, s_ref, sel = t0, 0.0, index >= 0
    else:                                           # from the first renormalisation after it
        t_ref, s_ref, sel = end[first], trace[first], index > first
    sel &= duration > 0.0                  # a target the last step had already passed
    return IntervalRecord(end=end[sel] - t_ref, duration=duration[sel],
                          logs=logs[sel], trace=trace[sel] - s_ref, sali=sal[sel],
                          samples_t=np.concatenate([p.samples_t for p in parts]),
                          samples_y=np.concatenate([p.samples_y for p in parts]),
                          steps=flow.steps)
