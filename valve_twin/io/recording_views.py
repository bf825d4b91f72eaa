"""An MCAP recording into the Rerun dashboard, with the project's own reader (pure).

The telemetry blocks give every sample (as the viz node logs them live); the monitor's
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
from valve_twin.io.rerun_views import DashboardLogger

TOPICS = ('/valve/telemetry', '/diagnostics', '/valve/chatter')
MONITOR_STATUS = 'valve_monitor: chatter'


def _number(values: dict[str, str], key: str) -> float | None:
    try:
        return float(values[key])
    except (KeyError, ValueError):
        return None


def log_recording(path: str | Path, logger: DashboardLogger) -> dict:
    """Log the recording's telemetry, figures and alarms; what was logged and the reader's
    integrity verdict."""
    reader = RecordingReader(path)
    factory = DecoderFactory()
    decoders: dict[str, object] = {}
    t_last, last_change = 0.0, None
    counts = {'samples': 0, 'alarms': 0, 'figures': 0}
    has_status = False
    for msg in reader.messages(TOPICS):
        if msg.topic not in decoders:
            decoders[msg.topic] = factory.decoder_for('cdr', reader.schemas[msg.type_name])
        value = decoders[msg.topic](msg.data)
        if msg.topic == '/valve/telemetry':
            block = np.asarray(value.data, dtype=float).reshape(-1, 5)
            if block.shape[0]:
                logger.telemetry(block)
                t_last = float(block[-1, 0])
                counts['samples'] += block.shape[0]
        elif msg.topic == '/diagnostics':
            for status in value.status:
                if status.name != MONITOR_STATUS:
                    continue
                has_status = True
                values = {kv.key: kv.value for kv in status.values}
                logger.figures(_number(values, 'window_end_sim_time') or t_last,
                               _number(values, 'finite_time_lambda_1'),
                               _number(values, 'sali'))
                counts['figures'] += 1
                change = _number(values, 'last_alarm_change_sim_time')
                if change is not None and change != last_change:
                    last_change = change
                    active = values.get('alarm') == 'true'
                    logger.alarm(change, active, _alarm_text(active, values))
                    counts['alarms'] += 1
        elif not has_status and (value.data or counts['alarms']):
            logger.alarm(t_last, bool(value.data), _alarm_text(bool(value.data), {}))
            counts['alarms'] += 1
    return {**counts, 'integrity': reader.integrity,
            'problems': [p for r in reader.reports for p in r.problems]}


def _alarm_text(active: bool, values: dict[str, str]) -> str:
    if not active:
        return 'chatter alarm cleared'
    detail = ', '.join(p for p in (values.get('label', ''),
                                   f"{float(values['dominant_hz']):.0f} Hz"
                                   if 'dominant_hz' in values else '') if p)
    return 'chatter alarm raised' + (f': {detail}' if detail else '')
