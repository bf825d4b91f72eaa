"""The one place that converts between ROS messages and core arrays (no physics here)."""

from __future__ import annotations

import math

import json

import numpy as np

from builtin_interfaces.msg import Time
from sensor_msgs.msg import FluidPressure, JointState
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension, String

from valve_twin import contract

TELEMETRY_COLUMNS = ','.join(contract.TELEMETRY_COLUMNS)     # the dimension labels
COMMAND_COLUMNS = ','.join(contract.COMMAND_COLUMNS)
ENVELOPE_COLUMNS = ','.join(contract.ENVELOPE_COLUMNS)
TRACKER_COLUMNS = ','.join(contract.TRACKER_COLUMNS)
MARGIN_COLUMNS = ','.join(contract.MARGIN_COLUMNS)


def stamp(t: float) -> Time:
    """Sim time [s] -> builtin_interfaces/Time (integer nanoseconds underneath)."""
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _rows(block: np.ndarray, columns: str) -> Float64MultiArray:
    """An (n, k) array as a row-major Float64MultiArray whose second dimension is labelled
    with the column names."""
    n, k = block.shape
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label='sample', size=n, stride=k * n),
                      MultiArrayDimension(label=columns, size=k, stride=k)]
    msg.data = np.ascontiguousarray(block, dtype=np.float64).ravel()
    return msg


def _array(msg: Float64MultiArray, k: int) -> np.ndarray:
    return np.frombuffer(msg.data, dtype=np.float64).reshape(-1, k) if len(msg.data) else \
        np.zeros((0, k))


def telemetry_block(t: np.ndarray, y: np.ndarray, q: np.ndarray) -> Float64MultiArray:
    """[n x 5] row-major block t [s], x [m], v [m/s], p [Pa], q [m^3/s]."""
    return _rows(np.column_stack([t, y, q]), TELEMETRY_COLUMNS)


def command_block(t: np.ndarray, q: np.ndarray) -> Float64MultiArray:
    """[n x 2] block of flow commands t [s sim time], q [m^3/s]."""
    return _rows(np.column_stack([t, q]), COMMAND_COLUMNS)


def command_array(msg: Float64MultiArray) -> np.ndarray:
    """Inverse of command_block: an (n, 2) array (ValueError if the size is not 2 n)."""
    return _array(msg, len(contract.COMMAND_COLUMNS))


def margin_block(t: float, m) -> Float64MultiArray:
    """One /valve/stability_margin row (contract.MARGIN_COLUMNS) from an
    analysis.margin.Margin at sim time t [s]."""
    lo, hi = m.nearest if m.nearest is not None else (math.nan, math.nan)
    row = [t, m.q, m.growth_rate, m.frequency_hz, m.damping_ratio, m.distance, lo, hi,
           float(m.multiple), float(m.bistable)]
    return _rows(np.array([row]), MARGIN_COLUMNS)


def tracker_block(rows: np.ndarray) -> Float64MultiArray:
    """[n x 13] block of the tracker's windows (contract.TRACKER_COLUMNS)."""
    return _rows(np.atleast_2d(rows), TRACKER_COLUMNS)


def envelope_block(t: np.ndarray, low: np.ndarray, high: np.ndarray) -> Float64MultiArray:
    """[n x 7] block: interval end t [s], then (min, max) of x [m], v [m/s], p [Pa]."""
    return _rows(np.column_stack([t, low[:, 0], high[:, 0], low[:, 1], high[:, 1],
                                  low[:, 2], high[:, 2]]), ENVELOPE_COLUMNS)


def envelope_array(msg: Float64MultiArray) -> np.ndarray:
    """Inverse of envelope_block: an (n, 7) array."""
    return _array(msg, len(contract.ENVELOPE_COLUMNS))


def received_block(msg: Float64MultiArray, logger) -> np.ndarray | None:
    """The (n, 5) block of a received telemetry message; None, with a warning on logger (a
    node's), if it is malformed."""
    try:
        return telemetry_array(msg)
    except ValueError as exc:
        logger.warning(f'ignoring a malformed telemetry block: {exc}')
        return None


def telemetry_array(msg: Float64MultiArray) -> np.ndarray:
    """Inverse of telemetry_block: an (n, 5) array."""
    return _array(msg, contract.N_TELEMETRY)


def model_message(values: dict[str, float]) -> String:
    """/valve/model: every ValveParams field [SI] as a JSON object."""
    return String(data=json.dumps(values, sort_keys=True))


def model_values(msg: String) -> dict:
    """Inverse of model_message (ValueError if it is not a JSON object)."""
    values = json.loads(msg.data)
    if not isinstance(values, dict):
        raise ValueError(f'/valve/model holds {type(values).__name__}, not an object')
    return values


def scalar_messages(t: float, x: float, v: float, p: float, force: float
                    ) -> tuple[Float64, Float64, FluidPressure, JointState]:
    """One decimated sample as the scalar topics carry it: /valve/displacement [m],
    /valve/velocity [m/s], /valve/pressure [Pa] and /valve/joint_states (joint 'poppet':
    position x, velocity v, effort = net force [N]), stamped with sim time t [s]."""
    msg_p = FluidPressure(fluid_pressure=float(p), variance=0.0)
    msg_p.header.stamp, msg_p.header.frame_id = stamp(t), 'valve'
    joint = JointState(name=['poppet'], position=[float(x)], velocity=[float(v)],
                       effort=[float(force)])
    joint.header.stamp = stamp(t)
    return Float64(data=float(x)), Float64(data=float(v)), msg_p, joint
