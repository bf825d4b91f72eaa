"""A recording's telemetry at full rate, one row or message per sample (pure: numpy,
pyarrow, mcap; no ROS import).

The twin records /valve/telemetry as blocks (one [n x 5] Float64MultiArray per chunk),
which plotting tools show as thousands of interleaved series, and its scalar topics at
1 kHz. `export` writes every sample of the telemetry instead, on sim time:
- `.csv` / `.parquet`: columns t_s, x_m, v_m_s, p_pa, q_m3_s and chatter (the alarm
  state, 0 or 1, at each sample);
- `.mcap` (ROS 2 profile, CDR, for Foxglove and `ros2 bag`): per-sample channels
  `EXPORT_TOPICS` (std_msgs/Float64 each, SI units), the alarm on /valve/chatter
  (std_msgs/Bool) where it changes, and the monitor's figures on /valve/monitor/<name>
  (std_msgs/Float64) where it reported them. Every message's log and publish time is its
  sim time [ns], so a plot's time axis is sim time (starting at the epoch).
The alarm takes the sim time of the telemetry recorded before it (the monitor reports on
the samples it has seen), a monitor report the end of the window it describes.
"""

from __future__ import annotations

from pathlib import Path
import struct
import sys
import time
from typing import Callable, Iterator

import numpy as np

from valve_twin.contract import (CHATTER, DIAGNOSTICS, N_TELEMETRY, P, Q, STATUS_MONITOR, T,
                                 TELEMETRY, V, X)
from valve_twin.io.tables import COLUMNS

EXPORT_TOPICS = {'/valve/x': X, '/valve/v': V, '/valve/p': P, '/valve/q': Q}
"""Per-sample topic -> telemetry column (lift [m], velocity [m/s], pressure [Pa], flow
[m³/s])."""
MONITOR_PREFIX = '/valve/monitor/'
SUFFIXES = ('.csv', '.parquet', '.mcap')
FLOAT64_SCHEMA = 'float64 data'
BOOL_SCHEMA = 'bool data'
_CDR_HEADER = b'\x00\x01\x00\x00'          # CDR, little endian


def float64_cdr(value: float) -> bytes:
    """A std_msgs/msg/Float64 serialized as CDR (encapsulation header, then the double)."""
    return _CDR_HEADER + struct.pack('<d', value)


def bool_cdr(value: bool) -> bytes:
    """A std_msgs/msg/Bool serialized as CDR."""
    return _CDR_HEADER + (b'\x01' if value else b'\x00')


class RecordingSamples:
    """The telemetry, alarm changes and monitor figures of a recording, on sim time."""

    def __init__(self, path: str | Path) -> None:
        from mcap_ros2.decoder import DecoderFactory
        from valve_twin.io.mcap_reader import RecordingReader
        self.reader = RecordingReader(path)
        factory = DecoderFactory()
        decoders: dict[str, Callable] = {}
        blocks, alarms, figures = [], [], []
        t_last = 0.0
        for msg in self.reader.messages([TELEMETRY, CHATTER, DIAGNOSTICS]):
            if msg.topic not in decoders:
                decoders[msg.topic] = factory.decoder_for(
                    'cdr', self.reader.schemas[msg.type_name])
            value = decoders[msg.topic](msg.data)
            if msg.topic == TELEMETRY:
                data = np.asarray(value.data, dtype=float)
                if data.size and data.size % N_TELEMETRY == 0:
                    blocks.append(data.reshape(-1, N_TELEMETRY))
                    t_last = float(blocks[-1][-1, T])
            elif msg.topic == CHATTER:
                alarms.append((t_last, bool(value.data)))
            else:
                for status in value.status:
                    if status.name == STATUS_MONITOR:
                        values = {kv.key: kv.value for kv in status.values}
                        figures.append((_window_end(values, t_last), values))
        self.samples = np.concatenate(blocks) if blocks else np.zeros((0, N_TELEMETRY))
        """[n x 5] every telemetry sample: t [s], x [m], v [m/s], p [Pa], q [m³/s]."""
        self.alarms = alarms            #: [(sim time s, active)] as recorded
        self.figures = figures          #: [(sim time s, {name: text})] monitor reports

    def chatter_column(self) -> np.ndarray:
        """The alarm state (0/1) at each sample: the last change at or before it."""
        state = np.zeros(self.samples.shape[0])
        t = self.samples[:, T]
        for t_change, active in self.alarms:
            state[t >= t_change] = float(active)
        return state

    def numeric_figures(self) -> Iterator[tuple[float, str, float]]:
        """(sim time s, name, value) of every finite number the monitor reported."""
        for t, values in self.figures:
            for name, text in values.items():
                try:
                    number = float(text)
                except ValueError:
                    continue
                if np.isfinite(number):
                    yield t, name, number


def _window_end(values: dict[str, str], t_last: float) -> float:
    """The sim time of a monitor report: the end of the window it describes, else the
    last telemetry recorded before it."""
    try:
        t = float(values.get('window_end_sim_time', 'nan'))
    except ValueError:
        t = float('nan')
    return t if np.isfinite(t) else t_last


def export(source: str | Path, target: str | Path, progress: bool = False) -> dict:
    """Write the recording at `source` to `target` (.csv, .parquet or .mcap); returns
    what was written (samples, messages, the recording's integrity)."""
    target = Path(target)
    suffix = target.suffix.lower()
    if suffix not in SUFFIXES:
        raise ValueError(f'{target}: use a {", ".join(SUFFIXES)} file')
    rec = RecordingSamples(source)
    written = {'path': str(target), 'samples': int(rec.samples.shape[0]),
               'alarm_changes': len(rec.alarms), 'monitor_reports': len(rec.figures),
               'integrity': rec.reader.integrity}
    if suffix == '.mcap':
        written['messages'] = _write_mcap(rec, target, progress)
    else:
        _write_table(rec, target)
    return written


def _write_table(rec: RecordingSamples, target: Path) -> None:
    columns = dict(zip(COLUMNS, rec.samples.T, strict=True))
    columns['chatter'] = rec.chatter_column()
    if target.suffix.lower() == '.parquet':
        import pyarrow as pa
        import pyarrow.parquet as pq
        pq.write_table(pa.table(columns), target)
    else:
        np.savetxt(target, np.column_stack(list(columns.values())), delimiter=',',
                   header=','.join(columns), comments='', fmt='%.17g')


def _ns(t: float) -> int:
    return int(round(t * 1e9))


def _write_mcap(rec: RecordingSamples, target: Path, progress: bool) -> int:
    from mcap.writer import CompressionType, Writer
    with open(target, 'wb') as f:
        writer = Writer(f, compression=CompressionType.ZSTD)
        writer.start(profile='ros2', library='valve_twin export')
        float64 = writer.register_schema('std_msgs/msg/Float64', 'ros2msg',
                                         FLOAT64_SCHEMA.encode())
        boolean = writer.register_schema('std_msgs/msg/Bool', 'ros2msg', BOOL_SCHEMA.encode())
        channels = {topic: writer.register_channel(topic, 'cdr', float64)
                    for topic in EXPORT_TOPICS}
        alarm = writer.register_channel(CHATTER, 'cdr', boolean)
        figures: dict[str, int] = {}
        count, shown = 0, time.monotonic()
        events = [(_ns(t), 1, alarm, bool_cdr(active)) for t, active in rec.alarms]
        for t, name, value in rec.numeric_figures():
            if name not in figures:
                figures[name] = writer.register_channel(MONITOR_PREFIX + name, 'cdr', float64)
            events.append((_ns(t), 2, figures[name], float64_cdr(value)))
        events.sort(key=lambda e: (e[0], e[1]), reverse=True)   # the next one last

        def flush(until: float) -> int:
            """Write the events up to log time `until` [ns]; how many."""
            n = 0
            while events and events[-1][0] <= until:
                stamp, _, channel, data = events.pop()
                writer.add_message(channel, stamp, data, stamp)
                n += 1
            return n

        for i, row in enumerate(rec.samples):
            stamp = _ns(row[T])
            count += flush(stamp)                               # log time order
            for topic, column in EXPORT_TOPICS.items():
                writer.add_message(channels[topic], stamp, float64_cdr(row[column]), stamp)
            count += len(EXPORT_TOPICS)
            if progress and time.monotonic() - shown > 5.0:
                shown = time.monotonic()
                print(f'valve-twin export: {i + 1} of {rec.samples.shape[0]} samples',
                      file=sys.stderr, flush=True)
        count += flush(float('inf'))
        writer.finish()
    return count
