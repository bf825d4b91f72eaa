"""The graph's topics: name, message type and QoS, in one table (the table in docs/topics.md).

The names come from `valve_twin.contract` (pure, importable without rclpy). The nodes
publish and subscribe with these profiles; the recorder subscribes to them and writes
them into the MCAP channel metadata; the replay node republishes with them.
"""

from __future__ import annotations

import dataclasses

from rclpy.qos import (DurabilityPolicy, HistoryPolicy, qos_profile_sensor_data, QoSProfile,
                       ReliabilityPolicy)

from valve_twin.contract import (CHATTER, CHATTER_WARNING, CLOCK, DIAGNOSTICS, DISPLACEMENT,  # noqa: F401
                                 ENVELOPE, FLOW_COMMAND, FLOW_RATE, JOINT_STATES, MODEL,
                                 PRESSURE, RIG_LIFT, RIG_PRESSURE, ROSOUT, SCALAR_TOPICS,
                                 STABILITY_MARGIN,
                                 TELEMETRY, TRACKER_MISMATCH, TRACKER_RESIDUAL, VELOCITY)

TELEMETRY_QOS = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
COMMAND_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
"""Plain flow commands: the dyno sends one /clock tick's samples at once (20 at 1 kHz and
RTF 1), so the history holds a second of them."""
ALARM_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
MODEL_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""The sim's model description: latched, a late subscriber gets the current one."""
COMMAND_BLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                               durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""The dyno's look-ahead blocks: the latest one is all a late subscriber needs."""
DEFAULT_QOS = QoSProfile(depth=10)          # rclpy's `create_publisher(..., 10)`
FOREIGN_QOS = QoSProfile(depth=100)
"""A topic outside the graph: what the recorder starts from before it reads the publishers'
offer, and the replay's fallback where the recording holds none."""
SCALAR_QOS = qos_profile_sensor_data
"""The sim's low-rate scalar topics: best effort, as sensors publish."""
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
    Topic(TELEMETRY, 'std_msgs/msg/Float64MultiArray', TELEMETRY_QOS),
    Topic(ENVELOPE, 'std_msgs/msg/Float64MultiArray', TELEMETRY_QOS),
    Topic(DISPLACEMENT, 'std_msgs/msg/Float64', SCALAR_QOS),
    Topic(VELOCITY, 'std_msgs/msg/Float64', SCALAR_QOS),
    Topic(PRESSURE, 'sensor_msgs/msg/FluidPressure', SCALAR_QOS),
    Topic(JOINT_STATES, 'sensor_msgs/msg/JointState', SCALAR_QOS),
    Topic(FLOW_RATE, 'std_msgs/msg/Float64', COMMAND_QOS),
    Topic(FLOW_COMMAND, 'std_msgs/msg/Float64MultiArray', COMMAND_BLOCK_QOS),
    Topic(CHATTER, 'std_msgs/msg/Bool', ALARM_QOS),
    Topic(CHATTER_WARNING, 'std_msgs/msg/Bool', ALARM_QOS),
    Topic(STABILITY_MARGIN, 'std_msgs/msg/Float64MultiArray', DEFAULT_QOS),
    Topic(MODEL, 'std_msgs/msg/String', MODEL_QOS),
    Topic(CLOCK, 'rosgraph_msgs/msg/Clock', DEFAULT_QOS),
    Topic(DIAGNOSTICS, 'diagnostic_msgs/msg/DiagnosticArray', DEFAULT_QOS),
    Topic(ROSOUT, 'rcl_interfaces/msg/Log', ROSOUT_QOS),
]}
"""Every topic the graph publishes (what `record` takes by default)."""


RIG_QOS = QoSProfile(depth=5000, reliability=ReliabilityPolicy.BEST_EFFORT)
"""A rig's sensor topics as the tracker takes them: best effort (what a sensor driver
offers, and what a reliable one serves too), a deep queue for 20 kHz samples."""
RIG_RELIABLE_QOS = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
"""The same, reliable (the tracker's reliable_rig): nothing lost from a reliable publisher."""
RESIDUAL_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)

TRACKER_TOPICS = {t.name: t for t in [
    Topic(RIG_PRESSURE, 'sensor_msgs/msg/FluidPressure', RIG_QOS),
    Topic(RIG_LIFT, 'sensor_msgs/msg/JointState', RIG_QOS),
    Topic(TRACKER_RESIDUAL, 'std_msgs/msg/Float64MultiArray', RESIDUAL_QOS),
    Topic(TRACKER_MISMATCH, 'std_msgs/msg/Bool', ALARM_QOS),
]}
"""The rig's sensor topics the tracker subscribes (with the graph's /dyno/flow_rate) and
the tracker's own; not in GRAPH_TOPICS: a recorder takes them when named."""


def message_class(type_name: str):
    """'std_msgs/msg/Float64' -> the installed message class (ImportError if absent)."""
    import importlib
    package, kind, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)
