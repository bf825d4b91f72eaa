"""The one place that converts between ROS messages and core arrays (no physics here)."""

from __future__ import annotations

import numpy as np

from builtin_interfaces.msg import Time
from sensor_msgs.msg import FluidPressure, JointState
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension

TELEMETRY_COLUMNS = 't,x,v,p,q'


def stamp(t: float) -> Time:
    """Sim time [s] -> builtin_interfaces/Time (integer nanoseconds underneath)."""
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def telemetry_block(t: np.ndarray, y: np.ndarray, q: np.ndarray) -> Float64MultiArray:
    """[n x 5] row-major block t [s], x [m], v [m/s], p [Pa], q [m^3/s]."""
    block = np.column_stack([t, y, q])
    msg = Float64MultiArray()
    n = block.shape[0]
    msg.layout.dim = [MultiArrayDimension(label='sample', size=n, stride=5 * n),
                      MultiArrayDimension(label=TELEMETRY_COLUMNS, size=5, stride=5)]
    msg.data = block.ravel()
    return msg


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
    return np.frombuffer(msg.data, dtype=np.float64).reshape(-1, 5) if len(msg.data) else \
        np.zeros((0, 5))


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
