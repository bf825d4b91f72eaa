"""QoS profiles <-> the `offered_qos_profiles` channel metadata of rosbag2 (version 8).

Version 8 writes the policies as integers (the rmw enum values). A file without a
`rosbag2` metadata record is read by rosbag2 as version 8, so integers are what a
hand-written recording must carry (rosbag2's `qos.cpp` reads version 8 and earlier as
integers, later versions as names).
"""

from __future__ import annotations

import yaml
from rclpy.duration import Duration
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                       ReliabilityPolicy)

_DURATIONS = ('deadline', 'lifespan', 'liveliness_lease_duration')


def _duration(d: Duration) -> dict[str, int]:
    sec, nsec = divmod(d.nanoseconds, 1_000_000_000)
    return {'sec': int(sec), 'nsec': int(nsec)}


def qos_to_yaml(qos: QoSProfile) -> str:
    """One profile as rosbag2's v8 YAML list."""
    entry = {'history': int(qos.history.value), 'depth': int(qos.depth),
             'reliability': int(qos.reliability.value),
             'durability': int(qos.durability.value),
             **{name: _duration(getattr(qos, name)) for name in _DURATIONS},
             'liveliness': int(qos.liveliness.value),
             'avoid_ros_namespace_conventions': bool(qos.avoid_ros_namespace_conventions)}
    return yaml.safe_dump([entry], sort_keys=False)


def qos_from_yaml(text: str, default: QoSProfile) -> QoSProfile:
    """The first profile of offered_qos_profiles (v8 integers or v9+ names), else default."""
    try:
        entry = (yaml.safe_load(text) or [None])[0]
    except (yaml.YAMLError, IndexError, TypeError, KeyError):
        return default
    if not isinstance(entry, dict):
        return default
    try:
        return QoSProfile(
            history=_policy(HistoryPolicy, entry.get('history', 1)),
            depth=int(entry.get('depth', 10)) or 10,
            reliability=_policy(ReliabilityPolicy, entry.get('reliability', 1)),
            durability=_policy(DurabilityPolicy, entry.get('durability', 2)),
            liveliness=_policy(LivelinessPolicy, entry.get('liveliness', 1)))
    except (ValueError, KeyError, TypeError):
        return default


def _policy(enum, value):
    if isinstance(value, str):
        return enum[value.upper()]
    return enum(int(value))
