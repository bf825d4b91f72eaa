"""An MCAP recording into the Rerun dashboard, with the project's own reader (pure).

The telemetry blocks give the series (every sample of a recording up to a minute long,
the min/max overview beyond, as `rerun_views.offline_config` says); the monitor's
status on /diagnostics gives the finite-time exponent, SALI and the alarm changes at their
exact sim times; a recording without the monitor's status falls back to /valve/chatter
(stamped with the sim time of the telemetry received before it). Truncated or damaged
files are shown as far as the reader recovers them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from mcap_ros2.decoder import DecoderFactory

from valve_twin.io.mcap_reader import RecordingReader
from valve_twin.io.rerun_views import (alarm_text, DashboardLogger, MONITOR_STATUS,
                                       MonitorFigures, offline_config)

TOPICS = ('/valve/telemetry', '/diagnostics', '/valve/chatter')


def log_recording(path: str | Path, logger: DashboardLogger,
                  overview_hz: float | None = None) -> dict:
    """Log the recording's telemetry, figures and alarms; what was logged and the reader's
    integrity verdict. The series are decimated as `offline_config` says for the
    recording's span (overview_hz None: every sample up to a minute of log time)."""
    reader = RecordingReader(path)
    factory = DecoderFactory()
    decoders: dict[str, object] = {}
    monitor = MonitorFigures(logger)
    t_last = 0.0
    counts = {'samples': 0, 'alarms': 0, 'figures': 0}
    has_status = False                   # the alarms come from the monitor's status, if any
    first = last = None
    for m in reader.messages(['/diagnostics', '/valve/telemetry']):
        first = m.log_time_ns if first is None else first
        last = m.log_time_ns
        if m.topic == '/diagnostics' and not has_status:
            has_status = _is_monitor_status(m, reader, decoders, factory)
    span = (last - first) * 1e-9 if first is not None else None
    logger.config = offline_config(span, overview_hz)
    for msg in reader.messages(TOPICS):
        if msg.topic not in decoders:
            decoders[msg.topic] = factory.decoder_for('cdr', reader.schemas[msg.type_name])
        value = decoders[msg.topic](msg.data)
        if msg.topic == '/valve/telemetry':
            data = np.asarray(value.data, dtype=float)
            if data.size % 5:                        # not a telemetry block: skipped
                continue
            block = data.reshape(-1, 5)
            if block.shape[0]:
                logger.telemetry(block)
                t_last = float(block[-1, 0])
                counts['samples'] += block.shape[0]
        elif msg.topic == '/diagnostics':
            for status in value.status:
                if status.name == MONITOR_STATUS:
                    counts['figures'] += 1
                    counts['alarms'] += monitor.push({kv.key: kv.value for kv in status.values},
                                                     t_last)
        elif not has_status and (value.data or counts['alarms']):
            logger.alarm(t_last, bool(value.data), alarm_text(bool(value.data), {}))
            counts['alarms'] += 1
    return {**counts, 'overview_hz': logger.config.overview_hz, 'integrity': reader.integrity,
            'problems': [p for r in reader.reports for p in r.problems]}


def _is_monitor_status(msg, reader, decoders, factory) -> bool:
    if msg.topic not in decoders:
        decoders[msg.topic] = factory.decoder_for('cdr', reader.schemas[msg.type_name])
    return any(s.name == MONITOR_STATUS for s in decoders[msg.topic](msg.data).status)
