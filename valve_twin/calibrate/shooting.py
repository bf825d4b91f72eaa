"""The twin's prediction of a rig recording, piece by piece (pure: numpy and the project's
integrator).

Each piece (`pieces.Piece`) is simulated on its own from the twin's stable equilibrium at
the flow where it starts (the flow before the step for a piece that starts at a step),
under the measured flow (straight lines between its corners, steps at their fitted
instants), on a fine grid,
and seen through the sensors' filters; the prediction is then read at the measured sample
times. A piece whose equilibrium the twin cannot find starts from rest.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from valve_twin.calibrate.pieces import Layout
from valve_twin.calibrate.synthetic_rig import Sensor
from valve_twin.core.equilibria import primary_equilibrium, solve_equilibria
from valve_twin.core.flow_input import table_flow
from valve_twin.core.model import ValveModel
from valve_twin.core.params import ValveParams

FINE_PER_SAMPLE = 10
"""The twin is simulated at this many points per pressure sample."""
RTOL = 1e-6


@dataclasses.dataclass(frozen=True)
class Filters:
    """The transducers' filters (None: none): pressure and lift, as `Sensor`s whose
    rate_hz is the signal's sample rate [Hz]."""

    p: Sensor
    x: Sensor | None = None


def start_state(model: ValveModel, q: float) -> np.ndarray:
    """(x [m], v [m/s], p [Pa]) of the twin's stable equilibrium at flow q [m³/s] (rest
    when it has none)."""
    eq = primary_equilibrium(solve_equilibria(model, max(float(q), 0.0)))
    return np.zeros(3) if eq is None else eq.y


def predict(params: ValveParams, lay: Layout, tp: np.ndarray, tx: np.ndarray | None,
            filters: Filters) -> tuple[np.ndarray, np.ndarray | None, np.ndarray, np.ndarray]:
    """The twin's p [Pa] at the times tp [s] and x [m] at tx [s] (None without a lift),
    and the masks of the samples that count (inside a piece, after its t_compare)."""
    from valve_twin.integrate.session import simulate_rodas
    model = ValveModel(params)
    rate = filters.p.rate_hz * FINE_PER_SAMPLE
    p_out = np.full(tp.shape, np.nan)
    x_out = None if tx is None else np.full(tx.shape, np.nan)
    p_mask = np.zeros(tp.shape, bool)
    x_mask = None if tx is None else np.zeros(tx.shape, bool)
    for piece in lay.pieces:
        q_start = float(np.interp(piece.t0 - (1e-5 if piece.step else 0.0),
                                  lay.flow_t, lay.flow_q))
        y0 = start_state(model, q_start)
        sel = (lay.flow_t > piece.t0) & (lay.flow_t < piece.t1)
        ft = np.concatenate([[piece.t0], lay.flow_t[sel], [piece.t1]]) - piece.t0
        fq = np.interp(ft + piece.t0, lay.flow_t, lay.flow_q)
        keep = np.concatenate([[True], np.diff(ft) > 0])
        duration = piece.t1 - piece.t0
        traj = simulate_rodas(model, table_flow(ft[keep], fq[keep]), duration, y0=tuple(y0),
                              rate_hz=rate, rtol=RTOL)
        t_fine = traj.t + piece.t0
        dt = 1.0 / rate
        p_seen = filters.p.filter(dt, traj.p)
        inside = (tp >= piece.t0) & (tp <= piece.t1)
        p_out[inside] = np.interp(tp[inside], t_fine, p_seen)
        p_mask |= (tp >= piece.t_compare) & (tp <= piece.t1)
        if tx is not None:
            x_seen = traj.x if filters.x is None else filters.x.filter(dt, traj.x)
            inside_x = (tx >= piece.t0) & (tx <= piece.t1)
            x_out[inside_x] = np.interp(tx[inside_x], t_fine, x_seen)
            x_mask |= (tx >= piece.t_compare) & (tx <= piece.t1)
    p_mask &= np.isfinite(p_out)
    if x_mask is not None:
        x_mask &= np.isfinite(x_out)
    return p_out, x_out, p_mask, x_mask


def transducer(rate_hz: float, bandwidth_hz: float | None, order: int = 1) -> Sensor:
    """The pressure or lift transducer's filter as a Sensor (no noise: the filter only)."""
    if bandwidth_hz is not None and not (math.isfinite(bandwidth_hz) and bandwidth_hz > 0):
        raise ValueError(bandwidth_hz)
    return Sensor(rate_hz=float(rate_hz), bandwidth_hz=bandwidth_hz, order=order)
