"""The sim's messages serialized for a whole chunk at once (`_cdr`) are the messages
`_convert` builds: they deserialize to them and are as long as `serialize_message`'s bytes
(which may differ in padding: the serializer leaves it as it was in memory; ours is 0)."""

from __future__ import annotations

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from sensor_msgs.msg import FluidPressure, JointState
from std_msgs.msg import Float64, Float64MultiArray

from valve_twin.nodes import _cdr
from valve_twin.nodes._convert import (envelope_array, envelope_block, scalar_messages, stamp,
                                       telemetry_array, telemetry_block)


def _samples(n: int, seed: int = 3):
    rng = np.random.default_rng(seed)
    t = 12.5 + np.arange(n) * 1e-3 + rng.uniform(0, 1e-4, n)     # [s], not whole ns
    t[:2] = [0.0, 1.0 - 0.5e-9]        # a stamp at zero, one that rounds up to the next second
    x = rng.normal(1e-3, 1e-4, n)
    v = rng.normal(0.0, 0.1, n)
    p = rng.normal(2e6, 1e5, n)
    force = rng.normal(0.0, 5.0, n)
    return t, x, v, p, force


def _same(raw: bytes, msg) -> None:
    assert isinstance(raw, bytes) and len(raw) == len(serialize_message(msg))
    assert deserialize_message(raw, type(msg)) == msg


def test_scalar_bytes_are_the_messages_built_one_by_one():
    t, x, v, p, force = _samples(50)
    topics = _cdr.scalar_cdr(t, x, v, p, force)
    assert [len(raw) for raw in topics] == [50] * 4
    for i in range(50):
        expected = scalar_messages(t[i], x[i], v[i], p[i], force[i])
        for raw, msg in zip((topics[k][i] for k in range(4)), expected, strict=True):
            _same(raw, msg)
    assert _cdr.scalar_cdr(t, x, v, p, force) == topics           # padding and all


def test_scalar_messages_deserialize_with_their_values_and_stamps():
    t, x, v, p, force = _samples(5)
    xs, vs, ps, joints = _cdr.scalar_cdr(t, x, v, p, force)
    for i in range(5):
        assert deserialize_message(xs[i], Float64).data == x[i]
        assert deserialize_message(vs[i], Float64).data == v[i]
        msg_p = deserialize_message(ps[i], FluidPressure)
        assert msg_p.fluid_pressure == p[i] and msg_p.variance == 0.0
        assert msg_p.header.frame_id == 'valve' and msg_p.header.stamp == stamp(t[i])
        joint = deserialize_message(joints[i], JointState)
        assert list(joint.name) == ['poppet'] and joint.header.stamp == stamp(t[i])
        assert (list(joint.position), list(joint.velocity), list(joint.effort)) == \
            ([x[i]], [v[i]], [force[i]])
    assert deserialize_message(ps[1], FluidPressure).header.stamp.sec == 1   # rounded up


def test_no_samples_no_messages():
    assert _cdr.scalar_cdr(*(np.empty(0) for _ in range(5))) == ([], [], [], [])


@pytest.mark.parametrize('n', [0, 1, 400, 401])
def test_telemetry_bytes_are_those_of_telemetry_block(n):
    t, x, v, p, q = _samples(n) if n > 1 else (np.arange(n) * 1.0, *(np.ones(n),) * 4)
    y = np.column_stack([x, v, p])
    raw = _cdr.telemetry_cdr(t, y, q)
    msg = telemetry_block(t, y, q)
    _same(raw, msg)
    back = deserialize_message(raw, Float64MultiArray)
    assert back.layout == msg.layout
    np.testing.assert_array_equal(telemetry_array(back), np.column_stack([t, y, q]))


def test_envelope_bytes_are_those_of_envelope_block():
    t, x, v, p, force = _samples(20)
    low = np.column_stack([x, v, p, force])
    high = low + 1.0
    raw = _cdr.envelope_cdr(t, low, high)
    _same(raw, envelope_block(t, low, high))
    np.testing.assert_array_equal(envelope_array(deserialize_message(raw, Float64MultiArray)),
                                  envelope_array(envelope_block(t, low, high)))


def test_blocks_of_any_number_of_rows_have_their_own_sizes():
    one = _cdr.telemetry_cdr(np.zeros(3), np.zeros((3, 3)), np.zeros(3))
    two = _cdr.telemetry_cdr(np.zeros(4), np.zeros((4, 3)), np.zeros(4))
    assert telemetry_array(deserialize_message(one, Float64MultiArray)).shape == (3, 5)
    assert telemetry_array(deserialize_message(two, Float64MultiArray)).shape == (4, 5)
