"""The graph's topics: name, message type and QoS, in one table (DESIGN.md section 7).

The nodes publish and subscribe with these profiles; the recorder subscribes to them and
writes them into the MCAP channel metadata; the replay node republishes with them.
"""

from __future__ import annotations

import dataclasses

from rclpy.qos import (DurabilityPolicy, HistoryPolicy, qos_profile_sensor_data, QoSProfile,
                       ReliabilityPolicy)

TELEMETRY_QOS = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
ALARM_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
DEFAULT_QOS = QoSProfile(depth=10)          # rclpy's `create_publisher(..., 10)`
ROSOUT_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL,
                        history=HistoryPolicy.KEEP_LAST)


@dataclasses.dataclass(frozen=True)
class Topic:
    """One topic of the graph."""

    name: str
    type_name: str            #: as rosbag2 names it: 'std_msgs/msg/Float64MultiArray'
    qos: QoSProfile


GRAPH_TOPICS = {t.name: t for t in [
    Topic('/valve/telemetry', 'std_msgs/msg/Float64MultiArray', TELEMETRY_QOS),
    Topic('/valve/displacement', 'std_msgs/msg/Float64', qos_profile_sensor_data),
    Topic('/valve/velocity', 'std_msgs/msg/Float64', qos_profile_sensor_data),
    Topic('/valve/pressure', 'sensor_msgs/msg/FluidPressure', qos_profile_sensor_data),
    Topic('/valve/joint_states', 'sensor_msgs/msg/JointState', qos_profile_sensor_data),
    Topic('/dyno/flow_rate', 'std_msgs/msg/Float64', COMMAND_QOS),
    Topic('/valve/chatter', 'std_msgs/msg/Bool', ALARM_QOS),
    Topic('/clock', 'rosgraph_msgs/msg/Clock', DEFAULT_QOS),
    Topic('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', DEFAULT_QOS),
    Topic('/rosout', 'rcl_interfaces/msg/Log', ROSOUT_QOS),
]}
"""Every topic the graph publishes (what `record` takes by default)."""


def message_class(type_name: str):
    """'std_msgs/msg/Float64' -> the installed message class (ImportError if absent)."""
    import importlib
    package, kind, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)
