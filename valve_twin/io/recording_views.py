"""A recording (a bag directory or MCAP file) into the Rerun dashboard, with the project's
own reader (pure).

The telemetry blocks give the series (every sample of a recording of up to 1.2 million
samples, a minute of sim time at 20 kHz, the min/max overview beyond, as
`rerun_views.offline_config` says); the monitor's
status on /diagnostics gives the finite-time exponent, SALI and the alarm changes at their
exact sim times; a recording without the monitor's status falls back to /valve/chatter
(stamped with the sim time of the telemetry received before it). Truncated or damaged
files are shown as far as the reader recovers them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from mcap_ros2.decoder import DecoderFactory

from valve_twin.contract import CHATTER, DIAGNOSTICS, N_TELEMETRY, T, TELEMETRY
from valve_twin.io.mcap_reader import RecordingReader
from valve_twin.io.rerun_views import (alarm_text, DashboardLogger, MONITOR_STATUS,
                                       MonitorFigures, offline_config)

TOPICS = (TELEMETRY, DIAGNOSTICS, CHATTER)


def log_recording(path: str | Path, logger: DashboardLogger,
                  overview_hz: float | None = None) -> dict:
    """Log the recording's telemetry, figures and alarms; what was logged and the reader's
    integrity verdict. The series are decimated as `offline_config` says for the
    recording's length in samples (overview_hz None: every sample up to a minute of sim
    time at 20 kHz)."""
    reader = RecordingReader(path)
    decode = _Decoder(reader)
    monitor = MonitorFigures(logger)
    t_last = 0.0
    counts = {'samples': 0, 'alarms': 0, 'figures': 0}
    has_status = False                   # the alarms come from the monitor's status, if any
    first = last = None                  # telemetry blocks: their sim times tell the length
    for m in reader.messages([DIAGNOSTICS, TELEMETRY]):
        if m.topic == TELEMETRY:
            first = m if first is None else first
            last = m
        elif not has_status:
            has_status = any(s.name == MONITOR_STATUS for s in decode(m).status)
    logger.config = offline_config(_samples_between(first, last, decode), overview_hz)
    for msg in reader.messages(TOPICS):
        value = decode(msg)
        if msg.topic == TELEMETRY:
            data = np.asarray(value.data, dtype=float)
            if data.size % 5:                        # not a telemetry block: skipped
                continue
            block = data.reshape(-1, N_TELEMETRY)
            if block.shape[0]:
                logger.telemetry(block)
                t_last = float(block[-1, 0])
                counts['samples'] += block.shape[0]
        elif msg.topic == DIAGNOSTICS:
            for status in value.status:
                if status.name == MONITOR_STATUS:
                    counts['figures'] += 1
                    counts['alarms'] += monitor.push({kv.key: kv.value for kv in status.values},
                                                     t_last)
        elif not has_status and (value.data or counts['alarms']):
            logger.alarm(t_last, bool(value.data), alarm_text(bool(value.data), {}))
            counts['alarms'] += 1
    return {**counts, 'overview_hz': logger.config.overview_hz, 'integrity': reader.integrity,
            'problems': reader.problems}


class _Decoder:
    """msg -> the decoded ROS message, one CDR decoder per topic, made on first use."""

    def __init__(self, reader: RecordingReader) -> None:
        self.reader = reader
        self.factory = DecoderFactory()
        self.by_topic: dict[str, object] = {}

    def __call__(self, msg):
        if msg.topic not in self.by_topic:
            self.by_topic[msg.topic] = self.factory.decoder_for(
                'cdr', self.reader.schemas[msg.type_name])
        return self.by_topic[msg.topic](msg.data)


def _samples_between(first, last, decode: _Decoder) -> float | None:
    """About how many samples the telemetry holds: its sim-time span over the sample
    interval of its first block (None if that cannot be read)."""
    try:
        blocks = [np.asarray(decode(msg).data, float).reshape(-1, N_TELEMETRY)
                  for msg in (first, last)]
        dt = float(np.median(np.diff(blocks[0][:, T])))
        return (blocks[1][-1, T] - blocks[0][0, T]) / dt + 1
    except (AttributeError, KeyError, ValueError, IndexError, ZeroDivisionError):
        return None

