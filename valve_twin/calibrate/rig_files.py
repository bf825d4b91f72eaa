"""Rig recordings written as the contract reads them (pure: no rclpy): a table
(`write_rig_table`, .csv or .parquet) or a ROS 2 recording (`write_rig_bag`, a bag
directory or an .mcap file, std_msgs/Float64 flow at its log time, sensor_msgs/
FluidPressure pressure and sensor_msgs/JointState lift at their header stamps).

Numbers are written exactly: the CSV with 17 significant digits, Parquet and CDR as
float64; times in a recording are whole nanoseconds from `EPOCH_NS`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np

from valve_twin.calibrate.rig_data import (FLOW_TOPIC, FLOW_TYPE, LIFT_TOPIC, LIFT_TYPE,
                                           PRESSURE_TOPIC, PRESSURE_TYPE, RigData)
from valve_twin.errors import ParameterError

EPOCH_NS = 1_767_225_600 * 10**9          #: 2026-01-01T00:00:00Z, t = 0 of a written rig
LATENCY_S = 2e-4
"""[s] a stamped message (pressure, lift) is logged this long after its header stamp, as
a transport delay would: readers must take the stamp."""
SENSOR_QOS = ('- history: 1\n  depth: 100\n  reliability: 1\n  durability: 2\n'
              '  deadline:\n    sec: 0\n    nsec: 0\n  lifespan:\n    sec: 0\n    nsec: 0\n'
              '  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n  liveliness: 0\n'
              '  avoid_ros_namespace_conventions: false\n')
"""The offered QoS of the rig's topics (rosbag2's v8 YAML): reliable, keep last 100."""
META_NAME = 'valve_twin_rig'
JOINT = 'poppet'


def write_rig_table(rig: RigData, path: str | Path,
                    meta: Mapping[str, str] | None = None) -> Path:
    """Write t [s], q [m³/s], p [Pa] (and x [m]) as .csv (with `# key = value` comment
    lines for meta) or .parquet (meta in the schema metadata); never overwrites."""
    path = Path(path)
    if path.exists():
        raise ParameterError(f'{path} exists (never overwritten)')
    meta = dict(rig.meta if meta is None else meta)
    columns = {'t': rig.t, 'q': rig.q, 'p': rig.p}
    if rig.x is not None:
        columns['x'] = rig.x
    if path.suffix.lower() == '.csv':
        data = np.column_stack(list(columns.values()))
        with open(path, 'x', encoding='utf-8') as f:
            for key, value in meta.items():
                f.write(f'# {key} = {value}\n'.replace('\n', ' ').rstrip() + '\n')
            f.write(','.join(columns) + '\n')
            np.savetxt(f, data, fmt='%.17g', delimiter=',')
    elif path.suffix.lower() == '.parquet':
        import pyarrow as pa
        import pyarrow.parquet as pq
        table = pa.table({k: pa.array(v, pa.float64()) for k, v in columns.items()})
        table = table.replace_schema_metadata({k: str(v) for k, v in meta.items()})
        pq.write_table(table, path)
    else:
        raise ParameterError(f'{path}: a rig table is .csv or .parquet')
    return path


def _stamp(ns: int) -> dict[str, int]:
    return {'sec': ns // 10**9, 'nanosec': ns % 10**9}


def write_rig_bag(signals: Mapping[str, tuple[np.ndarray, np.ndarray]], path: str | Path,
                  meta: Mapping[str, str] | None = None, *, latency_s: float = LATENCY_S,
                  compression: str = 'zstd') -> Path:
    """Write the signals {q, p[, x]: (t [s], values [SI])} as a recording: a bag directory
    (path without .mcap) or one .mcap file; meta goes into a `valve_twin_rig` metadata
    record. Every message's times are EPOCH_NS + t in whole ns; stamped messages are
    logged latency_s [s] after their stamp."""
    from mcap_ros2._dynamic import serialize_dynamic
    from valve_twin.io.log_config import RecordConfig
    from valve_twin.io.mcap_writer import ChannelSpec, McapRecorder
    from valve_twin.io.msg_definitions import schema_text
    channels = {'q': (FLOW_TOPIC, FLOW_TYPE), 'p': (PRESSURE_TOPIC, PRESSURE_TYPE),
                'x': (LIFT_TOPIC, LIFT_TYPE)}
    unknown = sorted(set(signals) - set(channels))
    if unknown or 'q' not in signals or 'p' not in signals:
        raise ParameterError(f'write_rig_bag: signals must be q, p and optionally x, got '
                             f'{", ".join(signals)}')
    recorder = McapRecorder(path, RecordConfig(fsync_interval=0.0, compression=compression),
                            clock=lambda: 0.0)
    encoders = {}
    for name in signals:
        topic, type_name = channels[name]
        text = schema_text(type_name)
        recorder.add_channel(ChannelSpec(topic, type_name, text,
                                         {'offered_qos_profiles': SENSOR_QOS}))
        encoders[name] = serialize_dynamic(type_name, text)[type_name]
    latency_ns = int(round(latency_s * 1e9))
    pending = []
    for name, (t, values) in signals.items():
        stamps = EPOCH_NS + np.round(np.asarray(t) * 1e9).astype(np.int64)
        for i, (ns, value) in enumerate(zip(stamps.tolist(), np.asarray(values).tolist(),
                                            strict=True)):
            if name == 'q':
                pending.append((ns, 0, i, name, {'data': value}))
                continue
            header = {'stamp': _stamp(ns), 'frame_id': 'rig'}
            if name == 'p':
                msg = {'header': header, 'fluid_pressure': value, 'variance': 0.0}
            else:
                msg = {'header': header, 'name': [JOINT], 'position': [value],
                       'velocity': [], 'effort': []}
            pending.append((ns + latency_ns, 1 if name == 'p' else 2, i, name, msg))
    pending.sort(key=lambda item: item[:3])
    try:
        for log_ns, _, _, name, msg in pending:
            recorder.write(channels[name][0], encoders[name](msg), log_ns, log_ns)
        recorder.add_metadata(META_NAME, {k: str(v) for k, v in (meta or {}).items()})
    finally:
        recorder.close()
    return Path(path)
