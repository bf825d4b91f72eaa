"""What a rig recording holds, read from the measured signals alone (pure: numpy, scipy).

A calibration compares the twin with the valve only where the comparison means something.
This module finds, without the model:

- each signal's noise std (`noise_sigma`), from its second differences;
- the flow steps (`flow_steps`): jumps over one logged interval far larger than the
  flow's noise and its change on either side; the dyno's flow is sampled too slowly
  (1 kHz) to time a step, so `step_time` times it from the pressure, which answers within
  microseconds, through the transducer's filter (the fit then refines it);
- the flow between steps as straight lines (`flow_lines`);
- the chattering spans (`chatter_spans`): where the pressure's content above a few hundred
  Hz stands far above its noise for longer than a step's ringing;
- the pieces (`pieces`): the spans between those, each of which the twin simulates from
  its own equilibrium (multiple shooting), so that a chaotic span, whose trajectory no
  twin can follow, never leaves its phase in the next one.

Times are seconds on the recording's time base, flows m³/s, pressures Pa, lifts m.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.ndimage import uniform_filter1d

from valve_twin.calibrate.flow_lines import Line, evaluate, lines

STEP_SPAN_S = 1e-3
"""[s] a flow step completes within this span (the dyno's flow is logged at 1 kHz)."""
STEP_NOISE_FACTOR = 12.0
"""A flow step jumps by more than this many noise stds of one flow difference ..."""
STEP_SLOPE_FACTOR = 4.0
"""... and by more than this many times the flow's change in the interval on either side."""
CHATTER_WINDOW_S = 2e-3
"""[s] the span over which the pressure's high-passed RMS is taken."""
CHATTER_NOISE_FACTOR = 4.0
"""A span chatters where the high-passed RMS exceeds this many pressure noise stds ..."""
CHATTER_MIN_S = 5e-3
"""[s] ... for at least this long (a step's ringing dies sooner)."""
CHATTER_BEFORE_S = 1e-3
"""[s] left out before a chattering span."""
CHATTER_AFTER_S = 60e-3
"""[s] left out after a chattering span: the twin leaves chatter in another phase than the
valve, and the slowest mode at low flow takes tens of ms to forget it."""
CLEAR_STEP_SNR = 8.0
"""A pressure jump this many noise stds high times its flow step (`FlowStep.snr`)."""
CLEAR_STEP_WINDOW_S = 2e-5
"""[s] the fit moves a clearly timed step at most this far (or 5 of its stds)."""
STEP_SETTLE_S = 3e-3
"""[s] after the flow sample that ends a step, the twin's pressure is compared again (the
step's own rise lasts microseconds to 0.2 ms; its timing is uncertain by some 10 µs)."""
PIECE_SETTLE_S = 5e-3
"""[s] a piece that starts from the twin's equilibrium (not at a step) is compared from
this long after its start, when the start state is forgotten."""


def noise_sigma(values: np.ndarray) -> float:
    """Noise std of a signal [its unit], from the median absolute second difference (a
    smooth signal's second differences are far below white noise's, sqrt 6 sigma)."""
    d2 = np.diff(np.asarray(values, dtype=float), 2)
    if d2.size == 0:
        return 0.0
    mad = float(np.median(np.abs(d2 - np.median(d2))))
    return 1.4826 * mad / math.sqrt(6.0)


def flow_steps(tq: np.ndarray, q: np.ndarray) -> list[tuple[int, int]]:
    """(i, j): the flow steps between samples i and j of q (tq [s]): a change over one
    STEP_SPAN_S (j - i samples) above STEP_NOISE_FACTOR noise stds of such a change and
    above STEP_SLOPE_FACTOR times the change over the spans just before and after. A flow
    logged at 1 kHz steps between two samples; one interpolated onto a faster pressure's
    times (a table) between the two samples one logged interval apart."""
    q = np.asarray(q, dtype=float)
    w = max(1, int(round(STEP_SPAN_S / float(np.median(np.diff(tq))))))
    if q.size < 3 * w + 1:
        return []
    change = q[w:] - q[:-w]
    limit = STEP_NOISE_FACTOR * math.sqrt(2.0) * noise_sigma(q[::w])
    size = np.abs(change)
    steps: list[tuple[int, int]] = []
    for k in range(change.size):
        before = size[k - w] if k >= w else 0.0
        after = size[k + w] if k + w < change.size else 0.0
        if size[k] > limit and size[k] > STEP_SLOPE_FACTOR * max(before, after):
            if steps and k <= steps[-1][1]:          # the same step seen again: keep the larger
                if size[k] > size[steps[-1][0]]:
                    steps[-1] = (k, k + w)
                continue
            steps.append((k, k + w))
    return steps


def filtered_unit_step(t: np.ndarray, bandwidth_hz: float | None, order: int = 1,
                       damping: float = 1.0 / math.sqrt(2.0)) -> np.ndarray:
    """Response of the pressure transducer (first or second order, `bandwidth_hz` its
    corner or natural frequency; None: no filter) to a unit step at t = 0, at times t [s]."""
    t = np.asarray(t, dtype=float)
    if bandwidth_hz is None:
        return (t > 0).astype(float)
    w = 2.0 * math.pi * bandwidth_hz
    tau = np.clip(t, 0.0, None)
    if order == 1:
        out = 1.0 - np.exp(-w * tau)
    elif damping < 1.0:
        wd = w * math.sqrt(1.0 - damping ** 2)
        out = 1.0 - np.exp(-damping * w * tau) * (
            np.cos(wd * tau) + damping / math.sqrt(1.0 - damping ** 2) * np.sin(wd * tau))
    else:
        out = 1.0 - np.exp(-w * tau) * (1.0 + w * tau)
    return np.where(t > 0, out, 0.0)


def step_time(tp: np.ndarray, p: np.ndarray, t_before: float, t_after: float,
              bandwidth_hz: float | None, order: int = 1, resolution_s: float = 1e-6,
              sigma_p: float | None = None) -> tuple[float, float, float]:
    """Time [s] of a flow step known to lie in (t_before, t_after), and its std [s]: the
    pressure around it fitted as a level plus a jump seen through the transducer
    (`filtered_unit_step`), on a grid of `resolution_s`. The valve's own response takes
    microseconds, so the jump is as good as instantaneous at the pressure's sampling. The
    std comes from the cost's curvature at its minimum (var = 2 sigma² / cost''), sigma the
    pressure's noise std [Pa] (default: from the window's samples); it is at least the
    grid's resolution. Third: the jump's size over sigma (how clearly the pressure shows
    the step)."""
    sel = (tp >= t_before - 3e-4) & (tp <= t_after + 3e-4)
    t, y = tp[sel], p[sel]
    grid = np.arange(t_before + resolution_s, t_after, resolution_s)
    costs = np.empty(grid.size)
    jumps = np.empty(grid.size)
    for i, s in enumerate(grid):
        basis = np.stack([np.ones_like(t), filtered_unit_step(t - s, bandwidth_hz, order)], 1)
        coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
        costs[i] = float(np.sum((basis @ coef - y) ** 2))
        jumps[i] = coef[1]
    best = int(np.argmin(costs))
    sigma2 = (noise_sigma(y) if sigma_p is None else sigma_p) ** 2
    snr = abs(float(jumps[best])) / math.sqrt(sigma2) if sigma2 > 0 else math.inf
    near = slice(max(0, best - 5), min(grid.size, best + 6))
    sd = resolution_s
    if near.stop - near.start >= 3 and sigma2 > 0:
        curvature = 2.0 * np.polyfit(grid[near] - grid[best], costs[near], 2)[0]
        if curvature > 0:
            sd = max(resolution_s, math.sqrt(2.0 * sigma2 / curvature))
        else:
            sd = t_after - t_before
    return float(grid[best]), float(min(sd, t_after - t_before)), snr


def chatter_spans(tp: np.ndarray, p: np.ndarray, sigma_p: float) -> list[tuple[float, float]]:
    """(start, end) [s] of each span where the valve chatters: the pressure's RMS about its
    moving mean over CHATTER_WINDOW_S above CHATTER_NOISE_FACTOR sigma_p [Pa] for at least
    CHATTER_MIN_S."""
    rate = 1.0 / float(np.median(np.diff(tp)))
    width = max(3, int(round(CHATTER_WINDOW_S * rate)))
    high = p - uniform_filter1d(p, width, mode='nearest')
    rms = np.sqrt(uniform_filter1d(high ** 2, width, mode='nearest'))
    loud = rms > CHATTER_NOISE_FACTOR * sigma_p
    spans, i, n = [], 0, loud.size
    while i < n:
        if not loud[i]:
            i += 1
            continue
        j = i
        while j < n and loud[j]:
            j += 1
        if tp[j - 1] - tp[i] >= CHATTER_MIN_S:
            spans.append((float(tp[i]), float(tp[j - 1])))
        i = j
    return spans


@dataclasses.dataclass(frozen=True)
class Piece:
    """A span the twin simulates on its own: from `t0` [s] (at the equilibrium of the flow
    there, or of the flow before a step at `t0` when `step`), to `t1` [s]; its samples
    count from `t_compare` [s]. `kind` says what starts it: 'start' (the recording's),
    'step' or 'after chatter'."""

    t0: float
    t1: float
    t_compare: float
    kind: str
    step: bool = False


@dataclasses.dataclass(frozen=True)
class FlowStep:
    """A flow step: between the flow samples at t_before and t_after [s], timed at t [s]
    (std t_sd [s]) from the pressure; the flow q_before -> q_after [m³/s]."""

    t_before: float
    t_after: float
    t: float
    t_sd: float
    q_before: float
    q_after: float
    snr: float = 0.0
    """The pressure's jump at the step over its noise std: above CLEAR_STEP_SNR the
    pressure times the step and the fit only refines it near there."""


@dataclasses.dataclass(frozen=True)
class Layout:
    """What a recording holds: noise stds, flow steps, chattering spans, pieces, and the
    measured flow as straight lines between its corners, the twin's input (steps at their
    timed instants)."""

    sigma: dict[str, float]             #: noise std per signal [SI], outside chatter
    steps: list[FlowStep]
    chatter: list[tuple[float, float]]  #: chattering spans (start, end) [s]
    pieces: list[Piece]
    flow_t: np.ndarray                  #: times of the twin's flow table [s]
    flow_q: np.ndarray                  #: its values [m³/s] (steps rise in 1 µs)
    flow_lines: list[Line] = dataclasses.field(default_factory=list)
    """The straight lines the flow between steps is made of (`flow_lines`), with the
    noise's uncertainty of each."""


def _outside(t: np.ndarray, spans: list[tuple[float, float]]) -> np.ndarray:
    keep = np.ones(t.shape, bool)
    for a, b in spans:
        keep &= ~((t >= a - CHATTER_BEFORE_S) & (t <= b + CHATTER_BEFORE_S))
    return keep


def layout(series: dict[str, tuple[np.ndarray, np.ndarray]], p_bandwidth_hz: float | None,
           p_order: int = 1) -> Layout:
    """Read the recording's layout from its signals as recorded ({'q', 'p', ['x']}:
    (t [s], values [SI])), the pressure transducer's filter given."""
    tq, qm = (np.asarray(a, dtype=float) for a in series['q'])
    tp, pm = (np.asarray(a, dtype=float) for a in series['p'])
    chatter = chatter_spans(tp, pm, noise_sigma(pm))
    sigma = {}
    for name, (t, vals) in series.items():
        keep = _outside(np.asarray(t), chatter)
        sigma[name] = noise_sigma(np.asarray(vals)[keep] if keep.sum() > 10 else vals)
    chatter = chatter_spans(tp, pm, sigma['p'])
    ks = flow_steps(tq, qm)
    every = max(1, int(round(STEP_SPAN_S / float(np.median(np.diff(tq))))))
    sigma_q = noise_sigma(qm[::every])
    qs = qm.copy()
    flow = []
    for a, b in zip([0, *[j for _, j in ks]], [*[i + 1 for i, _ in ks], qm.size], strict=True):
        span = lines(tq[a:b:every], qm[a:b:every], sigma_q) if b - a > every else []
        if span:
            qs[a:b] = evaluate(span, tq[a:b])
            flow += span
    steps = []
    for i, j in ks:
        ts, sd, snr = step_time(tp, pm, float(tq[i]), float(tq[j]), p_bandwidth_hz, p_order,
                                sigma_p=sigma['p'])
        steps.append(FlowStep(float(tq[i]), float(tq[j]), ts, sd, float(qs[i]), float(qs[j]),
                              snr))
    inside_steps = np.zeros(tq.size, bool)
    for i, j in ks:
        inside_steps[i + 1:j] = True                  # a table's interpolated ramp
    flow_t, flow_q = list(tq[~inside_steps]), list(qs[~inside_steps])
    for st in steps:
        flow_t += [st.t - 0.5e-6, st.t + 0.5e-6]
        flow_q += [st.q_before, st.q_after]
    order = np.argsort(flow_t, kind='stable')
    ft, fq = np.asarray(flow_t)[order], np.asarray(flow_q)[order]
    keep = np.concatenate([[True], np.diff(ft) > 0])
    return Layout(sigma=sigma, steps=steps, chatter=chatter,
                  pieces=_pieces(float(tp[0]), float(tp[-1]), steps, chatter),
                  flow_t=ft[keep], flow_q=fq[keep], flow_lines=flow)


def with_step_times(lay: Layout, times: np.ndarray) -> Layout:
    """The layout with its flow steps at `times` [s] (each within its (t_before, t_after)):
    the flow table's step points moved, the pieces cut anew."""
    flow_t = lay.flow_t.copy()
    steps = []
    for st, t_new in zip(lay.steps, times, strict=True):
        at = np.abs(flow_t - st.t) <= 0.6e-6
        flow_t[at] += float(t_new) - st.t
        steps.append(dataclasses.replace(st, t=float(t_new)))
    t_start, t_end = lay.pieces[0].t0, lay.pieces[-1].t1
    return dataclasses.replace(lay, steps=steps, flow_t=flow_t,
                               pieces=_pieces(t_start, t_end, steps, lay.chatter))


def _pieces(t_start: float, t_end: float, steps, chatter) -> list[Piece]:
    """Cut [t_start, t_end] at every step and around every chattering span. A piece before
    a step ends at the flow sample before it, so which samples are compared does not
    depend on the step's fitted time."""
    blocked = [(a - CHATTER_BEFORE_S, b + CHATTER_AFTER_S) for a, b in chatter]

    def inside_chatter(t: float) -> bool:
        return any(a <= t <= b for a, b in blocked)

    # (start, compare from, kind, at a step, where the piece before ends)
    starts = [(t_start, t_start + PIECE_SETTLE_S, 'start', False, t_start)]
    for st in steps:
        if not inside_chatter(st.t):
            starts.append((st.t - 1e-5, st.t_after + STEP_SETTLE_S, 'step', True,
                           st.t_before))
    for _, b in blocked:
        if b < t_end:
            starts.append((b, b + PIECE_SETTLE_S, 'after chatter', False, b))
    starts.sort()
    pieces = []
    for i, (t0, tc, kind, step, _) in enumerate(starts):
        if inside_chatter(t0) and kind != 'after chatter':
            continue
        t1 = starts[i + 1][4] if i + 1 < len(starts) else t_end
        for a, _ in blocked:                       # stop where chatter begins
            if t0 < a < t1:
                t1 = a
        if t1 - tc > 1e-3:
            pieces.append(Piece(t0=t0, t1=t1, t_compare=tc, kind=kind, step=step))
    return pieces
