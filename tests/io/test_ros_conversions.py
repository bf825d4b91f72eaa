"""The ROS message conversions of the nodes (no graph): stamps, blocks, scalars, QoS YAML."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip('rclpy')

from rclpy.duration import Duration  # noqa: E402
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy,  # noqa: E402
                       QoSProfile, ReliabilityPolicy)

from valve_twin import contract  # noqa: E402
from valve_twin.nodes import _convert as cv  # noqa: E402
from valve_twin.nodes._qos_yaml import qos_from_yaml, qos_to_yaml  # noqa: E402


@pytest.mark.parametrize('t, sec, nanosec', [(0.0, 0, 0), (1.5, 1, 500_000_000),
                                             (2.0 - 1e-10, 2, 0), (1e-9, 0, 1),
                                             (12.345678901, 12, 345_678_901)])
def test_stamp_rounds_to_whole_nanoseconds(t, sec, nanosec):
    s = cv.stamp(t)
    assert (s.sec, s.nanosec) == (sec, nanosec)


def test_telemetry_block_layout_and_round_trip():
    t = np.array([0.0, 5e-5, 1e-4])
    y = np.arange(9.0).reshape(3, 3)
    q = np.array([1.0, 2.0, 3.0])
    msg = cv.telemetry_block(t, y, q)
    rows, cols = msg.layout.dim
    assert (rows.label, rows.size, rows.stride) == ('sample', 3, 15)
    assert (cols.label, cols.size, cols.stride) == (','.join(contract.TELEMETRY_COLUMNS), 5, 5)
    back = cv.telemetry_array(msg)
    np.testing.assert_array_equal(back, np.column_stack([t, y, q]))
    assert cv.telemetry_array(cv.telemetry_block(np.empty(0), np.empty((0, 3)),
                                                 np.empty(0))).shape == (0, 5)


def test_command_and_envelope_blocks_round_trip():
    cmd = cv.command_block(np.array([0.1, 0.2]), np.array([1e-3, 2e-3]))
    assert cmd.layout.dim[1].label == ','.join(contract.COMMAND_COLUMNS)
    np.testing.assert_array_equal(cv.command_array(cmd), [[0.1, 1e-3], [0.2, 2e-3]])
    low = np.array([[1.0, 2.0, 3.0]])
    high = np.array([[4.0, 5.0, 6.0]])
    env = cv.envelope_block(np.array([0.5]), low, high)
    assert env.layout.dim[1].size == 7
    np.testing.assert_array_equal(cv.envelope_array(env), [[0.5, 1.0, 4.0, 2.0, 5.0, 3.0, 6.0]])


def test_a_malformed_block_is_dropped_with_a_warning():
    class Logger:
        def __init__(self):
            self.lines = []

        def warning(self, text):
            self.lines.append(text)

    msg = cv.telemetry_block(np.array([0.0]), np.zeros((1, 3)), np.zeros(1))
    msg.data = msg.data[:4].tolist()
    log = Logger()
    assert cv.received_block(msg, log) is None
    assert len(log.lines) == 1 and log.lines[0].startswith('ignoring a malformed telemetry '
                                                           'block: ')
    good = cv.telemetry_block(np.array([0.0]), np.ones((1, 3)), np.zeros(1))
    np.testing.assert_array_equal(cv.received_block(good, log), [[0.0, 1, 1, 1, 0.0]])


def test_model_message_is_sorted_json_and_only_objects_come_back():
    msg = cv.model_message({'mass': 0.5, 'damping': 10.0})
    assert msg.data == json.dumps({'damping': 10.0, 'mass': 0.5})
    assert cv.model_values(msg) == {'mass': 0.5, 'damping': 10.0}
    msg.data = '[1, 2]'
    with pytest.raises(ValueError, match=r'^/valve/model holds list, not an object$'):
        cv.model_values(msg)


def test_scalar_messages_carry_the_sample_and_its_stamp():
    dx, dv, dp, joint = cv.scalar_messages(1.25, 1e-3, -0.5, 2e5, 0.75)
    assert (dx.data, dv.data) == (1e-3, -0.5)
    assert dp.fluid_pressure == 2e5 and dp.variance == 0.0
    assert dp.header.frame_id == 'valve'
    assert (dp.header.stamp.sec, dp.header.stamp.nanosec) == (1, 250_000_000)
    assert joint.name == ['poppet'] and list(joint.position) == [1e-3]
    assert list(joint.velocity) == [-0.5] and list(joint.effort) == [0.75]
    assert (joint.header.stamp.sec, joint.header.stamp.nanosec) == (1, 250_000_000)


def test_qos_to_yaml_writes_rosbag2_v8_integers():
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=7,
                     reliability=ReliabilityPolicy.BEST_EFFORT,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     liveliness=LivelinessPolicy.AUTOMATIC,
                     deadline=Duration(seconds=2, nanoseconds=5))
    entry, = __import__('yaml').safe_load(qos_to_yaml(qos))
    assert entry['history'] == 1 and entry['depth'] == 7
    assert entry['reliability'] == 2 and entry['durability'] == 1
    assert entry['liveliness'] == 1
    assert entry['deadline'] == {'sec': 2, 'nsec': 5}
    assert entry['avoid_ros_namespace_conventions'] is False
    assert list(entry)[:4] == ['history', 'depth', 'reliability', 'durability']
    back = qos_from_yaml(qos_to_yaml(qos), QoSProfile(depth=1))
    assert (back.history, back.depth, back.reliability, back.durability) == \
        (HistoryPolicy.KEEP_LAST, 7, ReliabilityPolicy.BEST_EFFORT,
         DurabilityPolicy.TRANSIENT_LOCAL)


def test_qos_from_yaml_reads_names_defaults_and_falls_back():
    default = QoSProfile(depth=3)
    named = qos_from_yaml('- history: keep_all\n  reliability: best_effort\n'
                          '  durability: volatile\n  liveliness: automatic\n', default)
    assert named.history == HistoryPolicy.KEEP_ALL
    assert named.reliability == ReliabilityPolicy.BEST_EFFORT
    assert named.durability == DurabilityPolicy.VOLATILE
    bare = qos_from_yaml('- {}\n', default)                 # every policy at its default
    assert (bare.history, bare.depth, bare.reliability, bare.durability, bare.liveliness) == \
        (HistoryPolicy.KEEP_LAST, 10, ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE,
         LivelinessPolicy.AUTOMATIC)
    assert qos_from_yaml('- depth: 0\n', default).depth == 10     # 0: the default depth
    manual = qos_from_yaml('- liveliness: 3\n', default)
    assert manual.liveliness == LivelinessPolicy.MANUAL_BY_TOPIC
    for text in ('', '[]', '- 5\n', 'a: [\n', '- history: nonsense\n', '- depth: x\n',
                 '{a: 1}'):
        assert qos_from_yaml(text, default) is default, text
