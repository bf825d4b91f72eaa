"""`valve-twin export`: every telemetry sample on sim time, as a table or as per-sample
MCAP channels (read back with mcap_ros2's decoder, not the writer's own code)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from conftest import REPO, run_cli
from valve_twin.contract import CHATTER, P, Q, T, V, X
from valve_twin.io.export import (bool_cdr, EXPORT_TOPICS, float64_cdr, MONITOR_PREFIX,
                                  RecordingSamples)
from valve_twin.io.tables import COLUMNS

SAMPLE = REPO / 'recordings' / 'sample_chatter.mcap'
LAYOUT = REPO / 'foxglove' / 'valve_twin_export.layout.json'


def _monitor_recording(path):
    """Telemetry of 0.3 s (20 kHz) and two monitor reports, for windows ending at 0.25 s
    and 0.3 s, written as the record node writes them."""
    from mcap_ros2._dynamic import serialize_dynamic
    from valve_twin.contract import DIAGNOSTICS, STATUS_MONITOR, TELEMETRY
    from valve_twin.io.mcap_writer import ChannelSpec, McapRecorder
    from valve_twin.io.msg_definitions import schema_text
    kinds = {TELEMETRY: 'std_msgs/msg/Float64MultiArray',
             DIAGNOSTICS: 'diagnostic_msgs/msg/DiagnosticArray'}
    encode = {topic: serialize_dynamic(kind, schema_text(kind))[kind]
              for topic, kind in kinds.items()}
    rec = McapRecorder(path)
    for topic, kind in kinds.items():
        rec.add_channel(ChannelSpec(topic, kind, schema_text(kind)))
    t = np.arange(6001) / 20000.0
    block = np.column_stack([t, 1e-4 * np.sin(2e3 * t), t, t, t])
    layout = {'dim': [], 'data_offset': 0}
    rec.write(TELEMETRY, encode[TELEMETRY]({'layout': layout, 'data': block.ravel().tolist()}),
              1, 1)
    for n, end in enumerate((0.25, 0.3)):
        status = {'level': 0, 'name': STATUS_MONITOR, 'message': '', 'hardware_id': '',
                  'values': [{'key': 'window_end_sim_time', 'value': repr(end)},
                             {'key': 'dominant_hz', 'value': '743.0'},
                             {'key': 'label', 'value': 'periodic'}]}
        rec.write(DIAGNOSTICS, encode[DIAGNOSTICS]({'header': {'stamp': {'sec': 0, 'nanosec': 0},
                                                              'frame_id': ''},
                                                   'status': [status]}), 2 + n, 2 + n)
    rec.close()
    return path


@pytest.fixture(scope='module')
def sample():
    return RecordingSamples(SAMPLE)


def test_the_cdr_of_a_float64_and_a_bool_is_what_ros_serializes():
    from mcap_ros2._dynamic import serialize_dynamic
    from valve_twin.io.msg_definitions import schema_text
    f64 = serialize_dynamic('std_msgs/msg/Float64', schema_text('std_msgs/msg/Float64'))
    b = serialize_dynamic('std_msgs/msg/Bool', schema_text('std_msgs/msg/Bool'))
    for value in (0.0, -1.5e-3, 2.0 ** 60, float('inf')):
        assert float64_cdr(value) == f64['std_msgs/msg/Float64']({'data': value})
    for value in (False, True):
        assert bool_cdr(value) == b['std_msgs/msg/Bool']({'data': value})


def test_the_mcap_export_has_every_sample_at_its_sim_time(tmp_path, sample):
    out = tmp_path / 'full.mcap'
    written = json.loads(run_cli('export', str(SAMPLE), '--to', str(out), '--json').stdout)
    assert written['samples'] == sample.samples.shape[0] > 10_000
    decode = DecoderFactory()
    got: dict[str, list] = {}
    with open(out, 'rb') as f:
        reader = make_reader(f)
        assert reader.get_header().profile == 'ros2'
        for schema, channel, msg in reader.iter_messages(log_time_order=False):
            value = decode.decoder_for(channel.message_encoding, schema)(msg.data).data
            got.setdefault(channel.topic, []).append((msg.log_time, msg.publish_time, value))
    stamps = np.round(sample.samples[:, T] * 1e9).astype(np.int64)
    for topic, column in EXPORT_TOPICS.items():
        log, publish, values = (np.array(c) for c in zip(*got[topic], strict=True))
        np.testing.assert_array_equal(log, stamps)           # 20 kHz, on sim time
        np.testing.assert_array_equal(publish, stamps)
        np.testing.assert_array_equal(values, sample.samples[:, column])
    assert [(t, bool(v)) for t, _, v in got[CHATTER]] == \
        [(int(round(t * 1e9)), a) for t, a in sample.alarms]
    assert written['messages'] == sum(len(v) for v in got.values())


def test_the_tables_have_the_samples_and_the_alarm_state(tmp_path, sample):
    from valve_twin.io.tables import read_trajectory_columns
    on = next(t for t, active in sample.alarms if active)
    for suffix in ('.parquet', '.csv'):
        out = tmp_path / f'full{suffix}'
        run_cli('export', str(SAMPLE), '--to', str(out))
        cols = read_trajectory_columns(out)
        assert list(cols) == [*COLUMNS, 'chatter']
        for name, k in zip(COLUMNS, (T, X, V, P, Q), strict=True):
            np.testing.assert_array_equal(cols[name], sample.samples[:, k])
        t = cols['t_s']
        assert not cols['chatter'][t < on].any() and cols['chatter'][t >= on].all()


def test_monitor_reports_go_out_at_the_end_of_their_window(tmp_path):
    """A recording with the monitor's status: its numbers as /valve/monitor/<name>."""
    from valve_twin.io.export import export
    path = _monitor_recording(tmp_path / 'with_status.mcap')
    written = export(path, tmp_path / 'fig.mcap')
    assert written['monitor_reports'] == 2
    with open(tmp_path / 'fig.mcap', 'rb') as f:
        msgs = [(c.topic, m.log_time) for _, c, m in make_reader(f).iter_messages()
                if c.topic.startswith(MONITOR_PREFIX)]
    assert (MONITOR_PREFIX + 'dominant_hz', 250_000_000) in msgs
    assert not any(topic.endswith('label') for topic, _ in msgs)     # text is no number


def test_the_foxglove_layout_plots_what_the_export_writes():
    layout = json.loads(LAYOUT.read_text())
    paths = {p['value'].rsplit('.', 1)[0] for panel in layout['configById'].values()
             for p in panel['paths']}
    monitor_keys = {'dominant_hz', 'finite_time_lambda_1', 'sali'}
    assert paths == set(EXPORT_TOPICS) | {CHATTER} | {MONITOR_PREFIX + k for k in monitor_keys}
    placed = json.dumps(layout['layout'])
    assert all(f'"{panel}"' in placed for panel in layout['configById'])


@pytest.mark.parametrize('args, fragment', [
    (['missing.mcap', '--to', 'x.csv'], 'missing.mcap: no recording there'),
    ([str(SAMPLE), '--to', 'x.txt'], 'use a .csv or .parquet or .mcap file'),
    ([str(SAMPLE), '--to', str(SAMPLE)], 'the recording itself'),
])
def test_bad_exports_are_refused_in_one_line(args, fragment):
    proc = run_cli('export', *args, check=False)
    assert proc.returncode == 2 and fragment in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
