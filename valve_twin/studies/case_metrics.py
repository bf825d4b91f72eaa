"""What one case of a study or sweep is: a run from rest at a constant flow, and its figures.

Pure module. A case is a set of parameter overrides and a flow rate; the run starts in
the paper's initial state (seated, at rest, zero gauge pressure, the flow stepped on at
t = 0) and lasts `duration` seconds. The stability criterion (docs/REPRODUCTION.md):

- `unstable`: a sustained oscillation: over the last quarter of the run the lift crosses
  its mean at least MIN_CROSSINGS times (it oscillates, rather than still opening
  slowly), its peak-to-peak is above SUSTAINED_AMPLITUDE of the stroke and at least
  SUSTAINED_RATIO of that over the third quarter (not dying out, as the slow focus of a
  low-flow equilibrium does). A
  damper valve in this state never gives a steady force for the flow, whatever happened at
  start-up;
- `transient_chatter`: no sustained oscillation, but a sequence of at least
  CHATTER_REBOUNDS rebounds from the upper stop (each a drop of more than REBOUND_DEPTH of
  the stroke below it after touching it, seen on the 20 kHz samples) before it settles:
  a decaying chattering sequence, start-up triggered;
- `stable`: neither.

For a sustained oscillation, `motion` is `periodic` when the spectral peak of the lift
holds at least PERIODIC_PEAK_FRACTION of its power, else `irregular`; with indicators=True
it is `periodic` or `chaotic` from the largest Lyapunov exponent per dominant period
(studies.indicators.analyse_run at rtol 1e-9, over the second half: costly, so only for
sustained cases and only when asked; `fixed_point` if at that tolerance it settles).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from valve_twin.chaos.spectra import summarize
from valve_twin.contract import OUTPUT_RATE_HZ
from valve_twin.core.equilibria import primary_equilibrium, solve_equilibria
from valve_twin.core.flow_input import constant_flow
from valve_twin.core.model import lpm_to_si, ValveModel
from valve_twin.core.params import ValveParams
from valve_twin.integrate.session import simulate_rodas
from valve_twin.studies.defaults import DEFAULT_DURATION, DEFAULT_RTOL

SUSTAINED_AMPLITUDE = 0.01     # of the stroke, peak-to-peak over the last quarter
SUSTAINED_RATIO = 0.5          # last quarter / third quarter, peak-to-peak
MIN_CROSSINGS = 4              # of the mean over the last quarter: two periods at least
CHATTER_REBOUNDS = 3
REBOUND_DEPTH = 1e-4
"""A rebound: a drop below the upper stop of more than this fraction of the stroke
(0.17 um at the baseline stroke): 30 times the static penetration of the penalty stop
under the largest hydraulic force of the tables (~50 N / 1e10 N/m = 5 nm) and over 1000
times the integrator's absolute x tolerance, so a flight off the stop, not contact
compliance or noise."""
SETTLE_BAND = 0.01             # of the stroke around the final lift
PERIODIC_PEAK_FRACTION = 0.3
RATE_HZ = OUTPUT_RATE_HZ       # [Hz] output grid of a case: the sim's telemetry rate


def rebounds(x: np.ndarray, x2: float, depth: float) -> int:
    """How often the sampled lift x [m] drops below x2 - depth after touching x2."""
    touched = False
    count = 0
    for at_stop, below in zip(x >= x2, x < x2 - depth, strict=True):
        if at_stop:
            touched = True
        elif below and touched:
            count += 1
            touched = False
    return count


def classify_run(t: np.ndarray, x: np.ndarray, duration: float, stroke: float,
                 lift_max: float) -> str:
    """'unstable', 'transient_chatter' or 'stable' for the lift samples x [m] at t [s]
    of a run over [0, duration] s (the criterion of the module's docstring), from any
    initial state."""
    last = x[t >= 0.75 * duration]
    third = x[(t >= 0.5 * duration) & (t < 0.75 * duration)]
    amplitude = float(np.ptp(last) / stroke)
    earlier = float(np.ptp(third) / stroke)
    crossings = int(np.count_nonzero(np.diff(np.signbit(last - last.mean()))))
    if (amplitude > SUSTAINED_AMPLITUDE and amplitude >= SUSTAINED_RATIO * earlier
            and crossings >= MIN_CROSSINGS):
        return 'unstable'
    if rebounds(x, lift_max, REBOUND_DEPTH * stroke) >= CHATTER_REBOUNDS:
        return 'transient_chatter'
    return 'stable'


def settling_time(t: np.ndarray, x: np.ndarray, band: float) -> float:
    """Last time [s] the lift is farther than band [m] from its final value (mean of the
    last 5 % of the run); 0 if never."""
    tail = x[int(0.95 * x.size):]
    outside = np.flatnonzero(np.abs(x - tail.mean()) > band)
    return float(t[outside[-1]]) if outside.size else 0.0


def equilibrium_figures(model: ValveModel, q: float) -> dict[str, Any] | None:
    """The primary equilibrium at q [m^3/s]: lift [m], pressure [Pa], stop, stability."""
    eq = primary_equilibrium(solve_equilibria(model, q))
    if eq is None:
        return None
    return {'x': eq.x, 'p': eq.p, 'on_stop': eq.on_stop, 'stable': bool(eq.stable),
            'max_real_eigenvalue': float(np.max(eq.eigenvalues.real))}


def lift_trace(t: np.ndarray, x: np.ndarray, rate_hz: float) -> list[float]:
    """The largest lift [m] in each 1/rate_hz of the run (a displacement map's row)."""
    bucket = np.floor(t * rate_hz + 1e-9).astype(np.int64)
    out = np.full(int(bucket[-1]) + 1, np.nan)
    np.fmax.at(out, bucket, x)
    return [float(v) for v in out]


def run_case(overrides: dict[str, float], q_lpm: float, *,
             duration: float = DEFAULT_DURATION, rtol: float = DEFAULT_RTOL,
             trace_hz: float = 0.0, indicators: bool = False,
             equilibria: bool = True) -> dict[str, Any]:
    """Simulate one case and return its figures (JSON-ready; SI units, flow in L/min);
    with trace_hz > 0 also `x_trace`, the largest lift per 1/trace_hz s; without
    equilibria, `equilibrium` is None (it costs about as much as the run)."""
    params = ValveParams().replace(**overrides)
    model = ValveModel(params)
    q = lpm_to_si(q_lpm)
    wall0 = time.perf_counter()
    traj = simulate_rodas(model, constant_flow(q), duration, rate_hz=RATE_HZ, rtol=rtol)
    wall = time.perf_counter() - wall0
    stroke = params.stroke
    half = traj.t >= duration / 2
    amplitude = float(np.ptp(traj.x[traj.t >= 0.75 * duration]) / stroke)
    n_rebounds = rebounds(traj.x, params.lift_max, REBOUND_DEPTH * stroke)
    cls = classify_run(traj.t, traj.x, duration, stroke, params.lift_max)
    spectrum = summarize(traj.x[half], RATE_HZ)
    sustained = cls == 'unstable'
    motion = (('periodic' if spectrum.peak_fraction >= PERIODIC_PEAK_FRACTION
               else 'irregular') if sustained else 'steady')
    per_cycle = None
    if indicators and sustained:
        from valve_twin.studies.indicators import analyse_run
        report = analyse_run(model, constant_flow(q), duration)
        per_cycle = report.lambda_1_per_cycle
        motion = report.motion              # periodic, chaotic, or fixed_point if it settled
    return {
        'overrides': dict(overrides), 'q_lpm': float(q_lpm), 'duration_s': duration,
        'class': cls,
        'motion': motion, 'lambda_1_per_cycle': per_cycle,
        'dominant_hz': spectrum.dominant_hz if sustained else None,
        'peak_fraction': spectrum.peak_fraction if sustained else None,
        'amplitude': amplitude, 'rebounds': n_rebounds,
        't_first_stop': traj.t_first_stop,
        'settling_time_s': None if sustained else settling_time(traj.t, traj.x,
                                                                SETTLE_BAND * stroke),
        'max_lift': float(traj.x.max()),
        'final': {'x': float(traj.x[-1]), 'v': float(traj.v[-1]), 'p': float(traj.p[-1])},
        'equilibrium': equilibrium_figures(model, q) if equilibria else None,
        'steps': traj.stats.steps, 'wall_s': wall,
        **({'x_trace': lift_trace(traj.t, traj.x, trace_hz)} if trace_hz > 0 else {}),
    }
