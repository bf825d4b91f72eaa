"""Serialized (CDR) messages of the sim's topics built for a whole chunk at once (numpy).

A publisher takes already-serialized bytes (`Publisher.publish(bytes)`, rmw's
publish_serialized_message): the scalar topics' ~4000 messages/s then cost no message
object, no Python-to-C conversion and no serialization each, and a telemetry block no
per-element check of `Float64MultiArray.data`. The bytes deserialize to the messages
`_convert` builds (a unit test compares them with `deserialize_message`).

The layout is plain CDR, little-endian (encapsulation header 00 01 00 00, then the fields,
each aligned to its own size counted from the end of the header; padding bytes 0; a string
is a uint32 length counting its NUL, the characters, the NUL; a sequence a uint32 count,
then its elements), what rmw_fastrtps gives for these types. Each layout is checked once,
at import, against the installed serializer: the probe's bytes must deserialize to the
probe message and be as long as `serialize_message` makes them (ValueError otherwise).

A message whose fields are fixed except some numbers (the scalar topics) has one fixed
layout: a template row repeated n times, the numbers written into their columns. A
Float64MultiArray is a prefix (its layout and sequence length: a template per number of
columns, the number of rows patched in) followed by the raw doubles.
"""

from __future__ import annotations

import functools
import struct

import numpy as np
from rclpy.serialization import deserialize_message, serialize_message

from valve_twin.nodes._convert import (_rows, ENVELOPE_COLUMNS, scalar_messages,
                                       TELEMETRY_COLUMNS)

_NS = 1_000_000_000
ENCAPSULATION = b'\x00\x01\x00\x00'      # CDR, little-endian, no options


class _Writer:
    """CDR little-endian, field by field; offsets of the fields marked by name."""

    def __init__(self) -> None:
        self.data = bytearray(ENCAPSULATION)
        self.fields: dict[str, tuple[int, str]] = {}

    def align(self, size: int) -> None:
        """Zero padding up to the next multiple of size bytes after the header."""
        self.data += bytes(-(len(self.data) - len(ENCAPSULATION)) % size)

    def _put(self, fmt: str, value, name: str | None = None) -> None:
        self.align(struct.calcsize(fmt))
        if name is not None:
            self.fields[name] = (len(self.data), fmt)
        self.data += struct.pack(fmt, value)

    def i32(self, value: int, name: str | None = None) -> None:
        self._put('<i', value, name)

    def u32(self, value: int, name: str | None = None) -> None:
        self._put('<I', value, name)

    def f64(self, value: float, name: str | None = None) -> None:
        self._put('<d', value, name)

    def string(self, text: str) -> None:
        raw = text.encode() + b'\x00'
        self.u32(len(raw))
        self.data += raw

    def header(self, stamp, frame_id: str) -> None:
        self.i32(stamp.sec, 'sec')
        self.u32(stamp.nanosec, 'nanosec')
        self.string(frame_id)


def _checked(data: bytes, msg) -> bytes:
    """data, if it deserializes to msg and is as long as serialize_message(msg)."""
    if len(data) != len(serialize_message(msg)) or deserialize_message(data, type(msg)) != msg:
        raise ValueError(f'the CDR layout of {type(msg).__name__} does not match the serializer')
    return data


class FixedLayout:
    """A message type's serialized bytes as a template with numeric fields at fixed offsets.

    template: the bytes of a probe message; fields: name -> (byte offset, struct format)."""

    def __init__(self, template: bytes, fields: dict[str, tuple[int, str]]) -> None:
        self.template = np.frombuffer(template, dtype=np.uint8)
        self.size = len(template)
        self.fields = {name: (offset, np.dtype(fmt)) for name, (offset, fmt) in fields.items()}

    def pack(self, n: int, **columns: np.ndarray) -> list[bytes]:
        """n messages, field name -> n values each (converted to the field's type);
        fields not given keep the template's value."""
        rows = np.empty((n, self.size), dtype=np.uint8)
        rows[:] = self.template
        for name, values in columns.items():
            offset, dtype = self.fields[name]
            rows[:, offset:offset + dtype.itemsize] = \
                np.asarray(values, dtype=dtype).reshape(n, 1).view(np.uint8)
        raw = rows.tobytes()
        size = self.size
        return [raw[i:i + size] for i in range(0, n * size, size)]


def _scalar_layouts() -> tuple[FixedLayout, FixedLayout, FixedLayout]:
    """std_msgs/Float64, sensor_msgs/FluidPressure and sensor_msgs/JointState as
    `scalar_messages` builds them (probe values: any)."""
    msg_x, _, msg_p, joint = scalar_messages(1.5, 1e-3, -0.25, 2e6, 3.0)
    scalar = _Writer()
    scalar.f64(msg_x.data, 'data')
    pressure = _Writer()
    pressure.header(msg_p.header.stamp, msg_p.header.frame_id)
    pressure.f64(msg_p.fluid_pressure, 'p')
    pressure.f64(msg_p.variance)
    joints = _Writer()
    joints.header(joint.header.stamp, joint.header.frame_id)
    joints.u32(len(joint.name))
    for name in joint.name:
        joints.string(name)
    for field, values in (('x', joint.position), ('v', joint.velocity),
                          ('force', joint.effort)):
        joints.u32(1)
        joints.f64(values[0], field)
    return tuple(FixedLayout(_checked(bytes(w.data), msg), w.fields)
                 for w, msg in ((scalar, msg_x), (pressure, msg_p), (joints, joint)))


SCALAR, PRESSURE, JOINTS = _scalar_layouts()


def stamps(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sim times [s] -> (sec, nanosec) of builtin_interfaces/Time, as `_convert.stamp`
    rounds them (to the nearest nanosecond, half to even)."""
    ns = np.rint(np.asarray(t, dtype=np.float64) * 1e9).astype(np.int64)
    return ns // _NS, ns % _NS


def scalar_cdr(t: np.ndarray, x: np.ndarray, v: np.ndarray, p: np.ndarray,
               force: np.ndarray) -> tuple[list[bytes], list[bytes], list[bytes], list[bytes]]:
    """n decimated samples as serialized /valve/displacement [m], /valve/velocity [m/s],
    /valve/pressure [Pa] and /valve/joint_states (position x, velocity v, effort = net
    force [N]) messages stamped with sim time t [s]: `_convert.scalar_messages` of each
    sample, one list of n per topic."""
    n = len(t)
    sec, nanosec = stamps(t)
    return (SCALAR.pack(n, data=x), SCALAR.pack(n, data=v),
            PRESSURE.pack(n, sec=sec, nanosec=nanosec, p=p),
            JOINTS.pack(n, sec=sec, nanosec=nanosec, x=x, v=v, force=force))


class _RowsPrefix:
    """The bytes of an (n, k) `_convert._rows` message up to its first double, for any
    n > 0: a template of the layout with n's three numbers patched in (the dimension
    labels, and so every offset, depend on k and the columns only)."""

    def __init__(self, k: int, columns: str) -> None:
        self.template, self.fields = self._write(2, k, columns)   # any n > 0 (checked)
        self.k = k

    @staticmethod
    def _write(n: int, k: int, columns: str) -> tuple[bytes, dict[str, tuple[int, str]]]:
        probe = np.arange(1.0, n * k + 1.0).reshape(n, k)
        msg = _rows(probe, columns)
        out = _Writer()
        out.u32(len(msg.layout.dim))
        for i, dim in enumerate(msg.layout.dim):
            out.string(dim.label)
            out.u32(dim.size, f'size{i}')
            out.u32(dim.stride, f'stride{i}')
        out.u32(msg.layout.data_offset)
        out.u32(n * k, 'count')
        if n * k:
            out.align(8)                        # the doubles' alignment
        prefix = bytes(out.data)
        _checked(prefix + probe.astype('<f8').tobytes(), msg)
        return prefix, out.fields

    def __call__(self, n: int) -> bytes:
        data = bytearray(self.template)
        for name, value in (('size0', n), ('stride0', n * self.k), ('count', n * self.k)):
            struct.pack_into(self.fields[name][1], data, self.fields[name][0], value)
        return bytes(data)


@functools.lru_cache(maxsize=16)
def _prefix(k: int, columns: str) -> _RowsPrefix:
    return _RowsPrefix(k, columns)


def rows_cdr(block: np.ndarray, columns: str) -> bytes:
    """An (n, k) array [its columns' units] serialized as the row-major Float64MultiArray
    `_convert._rows(block, columns)` (second dimension labelled with the columns)."""
    block = np.ascontiguousarray(block, dtype='<f8')
    n, k = block.shape
    if n == 0:                                  # no doubles, no alignment before them
        return _RowsPrefix._write(0, k, columns)[0]
    return _prefix(k, columns)(n) + block.tobytes()


def telemetry_cdr(t: np.ndarray, y: np.ndarray, q: np.ndarray) -> bytes:
    """`_convert.telemetry_block` serialized: [n x 5] rows t [s], x [m], v [m/s], p [Pa],
    q [m^3/s]."""
    return rows_cdr(np.column_stack([t, y, q]), TELEMETRY_COLUMNS)


def envelope_cdr(t: np.ndarray, low: np.ndarray, high: np.ndarray) -> bytes:
    """`_convert.envelope_block` serialized: [n x 7] rows interval end t [s], then (min, max)
    of x [m], v [m/s], p [Pa] (low, high: (n, >= 3) arrays of x, v, p first)."""
    return rows_cdr(np.column_stack([t, low[:, 0], high[:, 0], low[:, 1], high[:, 1],
                                     low[:, 2], high[:, 2]]), ENVELOPE_COLUMNS)
