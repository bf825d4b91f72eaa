"""What a recording holds: topics, counts, rates, duration, telemetry continuity, integrity.

Pure (no rclpy): messages are decoded from the file's own schemas with mcap_ros2, so any
rosbag2-style MCAP file or bag directory can be summarised; the telemetry blocks ([n x 5]:
t, x, v, p, q) are checked sample by sample for gaps in sim time. For a bag, the counts are
those read from its files; its metadata.yaml is compared with them (a recorder that did not
finish left the metadata of its last split).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from valve_twin.contract import N_TELEMETRY, T, TELEMETRY
from mcap_ros2.decoder import DecoderFactory

from valve_twin.io.bag_metadata import METADATA
from valve_twin.io.mcap_reader import RecordingReader

TELEMETRY_TOPIC = TELEMETRY
MAX_LISTED_GAPS = 20


def telemetry_times(blocks: list[np.ndarray]) -> np.ndarray:
    """The sim times [s] of every telemetry sample, in recorded order."""
    return np.concatenate(blocks) if blocks else np.zeros(0)


def telemetry_gaps(t: np.ndarray) -> dict:
    """Gaps in a sample-time series: where a step exceeds 1.5 nominal periods (the median
    step); samples missing in them; time going back (a restart of the sim)."""
    if t.size < 2:
        return {'count': 0, 'samples_missing': 0, 'restarts': 0, 'period_s': None,
                'samples': int(t.size), 'gaps': []}
    steps = np.diff(t)
    period = float(np.median(steps[steps > 0])) if np.any(steps > 0) else 0.0
    big = np.flatnonzero(steps > 1.5 * period) if period > 0 else np.zeros(0, int)
    missing = int(np.sum(np.round(steps[big] / period) - 1)) if big.size else 0
    return {'count': int(big.size), 'samples_missing': missing,
            'restarts': int(np.sum(steps < 0)), 'period_s': period, 'samples': int(t.size),
            'gaps': [[float(t[i]), float(t[i + 1])] for i in big[:MAX_LISTED_GAPS]]}


def summarize(path: str | Path) -> dict:
    """The `valve-twin info --json` object of a recording (one file or a split series)."""
    reader = RecordingReader(path)
    decoders: dict[str, object] = {}
    factory = DecoderFactory()
    counts: dict[str, int] = {}
    first: dict[str, int] = {}
    last: dict[str, int] = {}
    types: dict[str, str] = {}
    blocks: list[np.ndarray] = []
    undecodable = 0
    for msg in reader.messages():
        topic = msg.topic
        counts[topic] = counts.get(topic, 0) + 1
        first.setdefault(topic, msg.log_time_ns)
        last[topic] = msg.log_time_ns
        types[topic] = msg.type_name
        if topic != TELEMETRY_TOPIC:
            continue
        try:
            if topic not in decoders:
                decoders[topic] = factory.decoder_for('cdr', reader.schemas[msg.type_name])
            data = np.asarray(decoders[topic](msg.data).data, dtype=float)
            blocks.append(data.reshape(-1, N_TELEMETRY)[:, T])
        except Exception:                  # a block that does not decode: counted, skipped
            undecodable += 1
    start = min(first.values(), default=0)
    end = max(last.values(), default=0)
    topics = {}
    for topic in sorted(counts):
        span = (last[topic] - first[topic]) * 1e-9
        topics[topic] = {'type': types[topic], 'count': counts[topic],
                         'rate_hz': (counts[topic] - 1) / span if span > 0 else 0.0}
    t = telemetry_times(blocks)
    gaps = telemetry_gaps(t)
    gaps['undecodable_blocks'] = undecodable
    problems = reader.problems
    bag = _bag_entry(reader, sum(counts.values()), problems)
    return {
        'path': str(path),
        'bag': bag,
        'files': [str(r.path) for r in reader.reports],
        'size_bytes': sum(r.size for r in reader.reports),
        'profile': reader.reports[0].profile if reader.reports else '',
        'integrity': reader.integrity,
        'problems': problems,
        'messages': sum(counts.values()),
        'chunks': sum(r.chunks for r in reader.reports),
        'start_time_ns': start,
        'duration_s': (end - start) * 1e-9,
        'sim_time_s': [float(t.min()), float(t.max())] if t.size else None,
        'topics': topics,
        'telemetry_gaps': gaps,
    }


def _bag_entry(reader: RecordingReader, read: int, problems: list[str]) -> dict | None:
    """A bag's directory and what its metadata.yaml states (None: not a bag); a problem
    when the metadata counts other than the files hold."""
    layout = reader.layout
    if layout.bag is None:
        return None
    meta = layout.metadata
    entry = {'directory': str(layout.bag), 'metadata': meta is not None}
    if meta is None:
        return entry
    entry.update({'version': meta.get('version'),
                  'storage_identifier': meta.get('storage_identifier'),
                  'message_count': meta.get('message_count'),
                  'relative_file_paths': meta.get('relative_file_paths')})
    stated = meta.get('message_count')
    if isinstance(stated, int) and stated != read:
        problems.append(f'{METADATA} counts {stated} messages, the files hold {read}'
                        + (' (the recorder did not finish: its metadata is that of its '
                           'last split or start)' if read > stated else ''))
    return entry
