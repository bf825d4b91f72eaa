"""MCAP files in the rosbag2 layout: round trip, other tools, damaged files, full disks."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import serialize_message

from conftest import REPO, run_cli, VENV_BIN
from valve_twin.contract import (CHATTER, CLOCK, DIAGNOSTICS, FLOW_COMMAND, FLOW_RATE, MODEL,
                                 N_TELEMETRY, OUTPUT_RATE_HZ, P, Q, ROSOUT, SCALAR_TOPICS,
                                 STATUS_SIM, T, TELEMETRY, X)
from valve_twin.errors import RecordingError
from valve_twin.io.log_config import RecordConfig
from valve_twin.io.mcap_reader import RecordingReader, recording_files
from valve_twin.io.mcap_writer import ChannelSpec, McapRecorder
from valve_twin.io.msg_definitions import schema_text
from valve_twin.nodes._convert import scalar_messages, stamp, telemetry_block
from valve_twin.nodes._qos_yaml import qos_from_yaml, qos_to_yaml
from valve_twin.nodes.graph_topics import GRAPH_TOPICS

SAMPLE = REPO / 'recordings' / 'sample_chatter.mcap'
T0_NS = 1_800_000_000 * 10**9


def _graph_messages(n_blocks: int = 40):
    """(topic, message, log_ns, publish_ns) of every graph topic, as the nodes build them."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rcl_interfaces.msg import Log
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Bool, Float64
    rng = np.random.default_rng(1)
    out = []
    for k in range(n_blocks):
        t = k * 0.02 + np.arange(400) / OUTPUT_RATE_HZ
        y = rng.normal(size=(400, 3))
        ns = T0_NS + k * 20_000_000
        out.append((TELEMETRY, telemetry_block(t, y, rng.normal(size=400)), ns + 7,
                    ns))
        for i, topic in enumerate(SCALAR_TOPICS):
            out.append((topic, scalar_messages(t[0], *y[0], 1.5)[i], ns + 11 + i, ns + 3))
        out.append((FLOW_RATE, Float64(data=float(k)), ns + 20, ns + 19))
        out.append((CLOCK, Clock(clock=stamp(t[-1])), ns + 21, ns + 21))
    status = DiagnosticStatus(level=DiagnosticStatus.WARN, name=STATUS_SIM,
                              message='overruns', hardware_id='valve_twin',
                              values=[KeyValue(key='achieved_rtf', value='0.99')])
    out.append((DIAGNOSTICS, DiagnosticArray(status=[status]), T0_NS + 5, T0_NS + 4))
    out.append((CHATTER, Bool(data=True), T0_NS + 6, T0_NS + 6))
    out.append((ROSOUT, Log(level=Log.WARN, name='valve_sim', msg='hello', file='f.py',
                               function='g', line=7), T0_NS + 8, T0_NS + 8))
    return out


def _write(path: Path, messages, config: RecordConfig | None = None,
           clock=None) -> McapRecorder:
    rec = McapRecorder(path, config or RecordConfig(), **({'clock': clock} if clock else {}))
    for topic, spec in GRAPH_TOPICS.items():
        rec.add_channel(ChannelSpec(topic, spec.type_name, schema_text(spec.type_name),
                                    {'offered_qos_profiles': qos_to_yaml(spec.qos)}))
    for topic, msg, log_ns, pub_ns in messages:
        rec.write(topic, serialize_message(msg), log_ns, pub_ns)
    return rec


def _fields(obj) -> object:
    """A decoded message (rclpy class or mcap_ros2 dynamic class) as plain data."""
    if hasattr(obj, 'get_fields_and_field_types'):
        names = list(obj.get_fields_and_field_types())
    elif hasattr(obj, '__slots__'):
        names = list(obj.__slots__)
    else:
        if isinstance(obj, bytes) and len(obj) == 1:    # a `byte` field: rclpy b'\x01',
            return obj[0]                                # mcap_ros2 1
        if isinstance(obj, (list, tuple, np.ndarray)) or type(obj).__name__ == 'array':
            return [_fields(v) for v in obj]
        return obj
    return {n: _fields(getattr(obj, n)) for n in names}


def test_every_field_and_timestamp_survives_the_round_trip(tmp_path):
    messages = _graph_messages()
    path = tmp_path / 'rt.mcap'
    _write(path, messages).close()
    with open(path, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        summary = reader.get_summary()
        decoded = list(reader.iter_decoded_messages(log_time_order=False))
    assert header.profile == 'ros2'
    assert {s.encoding for s in summary.schemas.values()} == {'ros2msg'}
    assert {c.message_encoding for c in summary.channels.values()} == {'cdr'}
    assert {s.name for s in summary.schemas.values()} == \
        {t.type_name for t in GRAPH_TOPICS.values()}
    assert len(decoded) == len(messages)
    for (topic, msg, log_ns, pub_ns), (schema, channel, record, value) in \
            zip(messages, decoded, strict=True):
        assert channel.topic == topic and schema.name == GRAPH_TOPICS[topic].type_name
        assert (record.log_time, record.publish_time) == (log_ns, pub_ns)
        assert _fields(value) == _fields(msg), topic
    qos = qos_from_yaml(summary.channels[1].metadata['offered_qos_profiles'], None)
    assert qos.depth == GRAPH_TOPICS[summary.channels[1].topic].qos.depth


def test_rerun_accepts_the_sample_and_a_written_recording(tmp_path):
    path = tmp_path / 'rt.mcap'
    _write(path, _graph_messages(10)).close()
    for target in (SAMPLE, path):
        proc = subprocess.run([str(VENV_BIN / 'rerun'), 'mcap', 'check', str(target)],
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode == 0, proc.stdout + proc.stderr


def _chunk_ends(path: Path) -> list[tuple[int, int]]:
    """(end offset, messages so far) after each chunk of a complete file."""
    with open(path, 'rb') as f:
        summary = make_reader(f).get_summary()
    out, count = [], 0
    for index in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
        with open(path, 'rb') as f:
            f.seek(index.chunk_start_offset)
            data = f.read(index.chunk_length)
        from mcap.data_stream import ReadDataStream
        from mcap.records import Chunk
        from mcap.stream_reader import breakup_chunk
        import io
        chunk = Chunk.read(ReadDataStream(io.BytesIO(data[9:])))
        count += sum(1 for r in breakup_chunk(chunk) if type(r).__name__ == 'Message')
        out.append((index.chunk_start_offset + index.chunk_length, count))
    return out


def test_a_truncated_file_gives_every_message_of_its_complete_chunks(tmp_path):
    path = tmp_path / 'full.mcap'
    _write(path, _graph_messages(60), RecordConfig(chunk_size=64 * 1024)).close()
    ends = _chunk_ends(path)
    assert len(ends) >= 4
    cut = int(path.stat().st_size * 0.6)
    damaged = tmp_path / 'cut.mcap'
    damaged.write_bytes(path.read_bytes()[:cut])
    expected = max(n for end, n in ends if end <= cut)
    reader = RecordingReader(damaged)
    assert sum(1 for _ in reader.messages()) == expected
    assert reader.integrity == 'truncated'
    proc = run_cli('info', str(damaged), '--json')
    info = json.loads(proc.stdout)
    assert info['integrity'] == 'truncated' and info['messages'] == expected
    assert 'Traceback' not in proc.stderr and info['problems']


def test_a_flipped_bit_costs_one_chunk_and_is_reported(tmp_path):
    path = tmp_path / 'full.mcap'
    _write(path, _graph_messages(60), RecordConfig(chunk_size=64 * 1024)).close()
    ends = _chunk_ends(path)
    data = bytearray(path.read_bytes())
    end, n_before = ends[0]
    second_end, n_two = ends[1]
    data[(end + second_end) // 2] ^= 0x10               # inside the second chunk's data
    damaged = tmp_path / 'flip.mcap'
    damaged.write_bytes(bytes(data))
    total = ends[-1][1]
    proc = run_cli('info', str(damaged), '--json')
    info = json.loads(proc.stdout)
    assert info['integrity'] == 'corrupt'
    assert info['messages'] == total - (n_two - n_before)
    assert any('skipped' in p for p in info['problems'])
    text = run_cli('info', str(damaged)).stdout
    assert 'corrupt' in text and 'problem' in text


def test_not_an_mcap_file_is_a_clear_error(tmp_path):
    junk = tmp_path / 'junk.mcap'
    junk.write_bytes(b'hello world' * 10)
    proc = run_cli('info', str(junk), check=False)
    assert proc.returncode == 2 and 'not an MCAP file' in proc.stderr
    assert 'Traceback' not in proc.stderr
    proc = run_cli('info', str(tmp_path / 'missing.mcap'), check=False)
    assert proc.returncode == 2 and 'no recording at' in proc.stderr


def test_split_by_size_writes_a_series_that_reads_as_one(tmp_path):
    messages = _graph_messages(60)
    rec = _write(tmp_path / 'run.mcap', messages,
                 RecordConfig(split_size=200_000, chunk_size=32 * 1024))
    files = rec.close()
    assert len(files) >= 3 and files[0].name == 'run_0.mcap'
    assert recording_files(tmp_path / 'run.mcap') == files
    reader = RecordingReader(tmp_path / 'run.mcap')
    assert sum(1 for _ in reader.messages()) == len(messages)
    assert reader.integrity == 'complete'
    assert all(path.stat().st_size < 200_000 + 64 * 1024 for path in files[:-1])


def test_a_recording_is_never_overwritten(tmp_path):
    path = tmp_path / 'keep.mcap'
    path.write_bytes(b'precious')
    with pytest.raises(RecordingError, match='cannot create'):
        McapRecorder(path)
    assert path.read_bytes() == b'precious'


def test_a_slow_stream_is_on_disk_within_the_chunk_interval(tmp_path):
    """What a SIGKILL would leave: read the file while the recorder is still open."""
    now = [0.0]
    rec = _write(tmp_path / 'slow.mcap', _graph_messages(2),
                 RecordConfig(chunk_interval=0.5), clock=lambda: now[0])
    assert sum(1 for _ in RecordingReader(tmp_path / 'slow.mcap').messages()) == 0
    now[0] = 0.6
    rec.tick()
    reader = RecordingReader(tmp_path / 'slow.mcap')
    assert sum(1 for _ in reader.messages()) == len(_graph_messages(2))
    assert reader.integrity == 'truncated'
    rec.close()


def test_a_full_disk_stops_with_a_clear_error_and_keeps_what_was_written(tmp_path):
    script = tmp_path / 'fill.py'
    script.write_text(
        'import resource, signal, sys\n'
        f'sys.path[:0] = [{str(REPO / "tests")!r}, {str(REPO / "tests" / "io")!r}]\n'
        'signal.signal(signal.SIGXFSZ, signal.SIG_IGN)\n'
        'resource.setrlimit(resource.RLIMIT_FSIZE, (300_000, 300_000))\n'
        'from test_mcap_files import _write\n'
        'from valve_twin.errors import RecordingError\n'
        'try:\n'
        f'    _write(__import__("pathlib").Path({str(tmp_path / "full.mcap")!r}),\n'
        '           _write.__globals__["_graph_messages"](200))\n'
        'except RecordingError as exc:\n'
        '    print(exc)\n'
        '    sys.exit(3)\n')
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          timeout=120, env={**os.environ, 'PYTHONPATH': str(REPO)})
    assert proc.returncode == 3, proc.stdout + proc.stderr
    assert 'File too large' in proc.stdout and 'stay readable' in proc.stdout
    reader = RecordingReader(tmp_path / 'full.mcap')
    recovered = sum(1 for _ in reader.messages())
    assert recovered > 0 and reader.integrity == 'truncated'


def _telemetry_rows(path: Path) -> np.ndarray:
    """Every /valve/telemetry row (t, x, v, p, q) of a recording, in order."""
    reader = RecordingReader(path)
    messages = list(reader.messages([TELEMETRY]))
    decode = DecoderFactory().decoder_for('cdr', reader.schemas['std_msgs/msg/Float64MultiArray'])
    return np.concatenate([np.asarray(decode(m.data).data).reshape(-1, N_TELEMETRY)
                           for m in messages])


SAMPLE_EXACT_UNTIL = 0.109
"""[s] sim time up to which the sample's telemetry must agree to rounding: rest, the step at
0.1 s and the opening, up to the first impact on the upper stop (0.1092 s). The chatter
that follows amplifies the last bits in which CPUs differ (numba compiles for the host),
so from there on a run is the same orbit, compared by what it is: lift, velocity and
pressure ranges, mean pressure, dominant frequency."""


def test_the_sample_recording_is_what_its_script_makes(tmp_path):
    sys.path.insert(0, str(REPO / 'recordings'))
    try:
        import make_sample
    finally:
        sys.path.pop(0)
    fresh = make_sample.main(tmp_path / 'sample.mcap')
    assert SAMPLE.stat().st_size < 2_000_000
    shipped = list(RecordingReader(SAMPLE).messages())
    made = list(RecordingReader(fresh).messages())
    assert [(m.topic, m.log_time_ns) for m in shipped] == [(m.topic, m.log_time_ns) for m in made]
    for a, b in zip(shipped, made, strict=True):
        if a.topic in (FLOW_RATE, FLOW_COMMAND, CHATTER, MODEL, CLOCK):
            assert a.data == b.data, a.topic
    ref, new = _telemetry_rows(SAMPLE), _telemetry_rows(fresh)
    np.testing.assert_array_equal(ref[:, T], new[:, T])
    np.testing.assert_array_equal(ref[:, Q], new[:, Q])            # the commanded flow
    early = ref[:, T] <= SAMPLE_EXACT_UNTIL
    np.testing.assert_allclose(new[early, X:Q], ref[early, X:Q], rtol=1e-9, atol=1e-12)
    late = ref[:, T] > 0.3                                         # the chatter
    for k in range(X, Q):                                          # x, v, p ranges
        assert np.ptp(new[late, k]) == pytest.approx(np.ptp(ref[late, k]), rel=0.01), k
    assert abs(new[late, P].mean() - ref[late, P].mean()) <= 1e-3 * abs(ref[late, P].mean())
    freq = np.fft.rfftfreq(int(late.sum()), 1.0 / make_sample.RATE_HZ)

    def dominant(x):
        return freq[1 + np.argmax(np.abs(np.fft.rfft(x - x.mean()))[1:])]
    assert dominant(new[late, X]) == pytest.approx(dominant(ref[late, X]), rel=1e-3)


def test_a_flipped_bit_in_the_first_chunk_keeps_the_channels_of_the_summary(tmp_path):
    """The writer defines the channels inside the first chunk; the summary repeats them."""
    path = tmp_path / 'full.mcap'
    _write(path, _graph_messages(60), RecordConfig(chunk_size=64 * 1024)).close()
    ends = _chunk_ends(path)
    data = bytearray(path.read_bytes())
    data[ends[0][0] // 2] ^= 0x01
    damaged = tmp_path / 'first.mcap'
    damaged.write_bytes(bytes(data))
    reader = RecordingReader(damaged)
    assert sum(1 for _ in reader.messages()) == ends[-1][1] - ends[0][1]
    assert reader.integrity == 'corrupt'


def test_a_chunk_hidden_by_a_damaged_opcode_is_not_called_complete(tmp_path):
    path = tmp_path / 'full.mcap'
    _write(path, _graph_messages(60), RecordConfig(chunk_size=64 * 1024)).close()
    ends = _chunk_ends(path)
    data = bytearray(path.read_bytes())
    with open(path, 'rb') as f:
        second = sorted(make_reader(f).get_summary().chunk_indexes,
                        key=lambda c: c.chunk_start_offset)[1].chunk_start_offset
    assert data[second] == 0x06
    data[second] = 0x07                       # the chunk now reads as a message index
    damaged = tmp_path / 'opcode.mcap'
    damaged.write_bytes(bytes(data))
    proc = run_cli('info', str(damaged), '--json')
    info = json.loads(proc.stdout)
    assert info['integrity'] == 'corrupt'
    assert info['messages'] == ends[-1][1] - (ends[1][1] - ends[0][1])
    assert any('summary counts' in p for p in info['problems'])


def test_split_by_duration_and_never_over_an_old_series(tmp_path):
    messages = sorted(_graph_messages(60), key=lambda m: m[2])   # 1.2 s of log time
    rec = _write(tmp_path / 'run.mcap', messages, RecordConfig(split_duration=0.5))
    files = rec.close()
    assert [p.name for p in files] == ['run_0.mcap', 'run_1.mcap', 'run_2.mcap']
    for path in files:
        with open(path, 'rb') as f:
            times = [m.log_time for _, _, m in make_reader(f).iter_messages()]
        assert (max(times) - min(times)) * 1e-9 < 0.5
    assert sum(1 for _ in RecordingReader(tmp_path / 'run.mcap').messages()) == len(messages)
    with pytest.raises(RecordingError, match='run_0.mcap exists'):
        McapRecorder(tmp_path / 'run.mcap', RecordConfig(split_size=1e6))


def test_replay_order_is_log_time_within_the_window():
    from valve_twin.io.mcap_reader import RecordedMessage
    from valve_twin.nodes.replay_node import in_log_time_order
    rng = np.random.default_rng(3)
    times = np.arange(2000) * 1_000_000 + rng.integers(0, 50_000_000, 2000)  # 50 ms jitter
    msgs = [RecordedMessage('/a', 't', int(t), 0, i, b'') for i, t in enumerate(times)]
    out = [m.log_time_ns for m in in_log_time_order(msgs)]
    assert out == sorted(times.tolist())


def test_the_sample_is_in_log_time_order():
    times = [m.log_time_ns for m in RecordingReader(SAMPLE).messages()]
    assert times == sorted(times)


# -- rosbag2 bags ---------------------------------------------------------------------------
def _write_bag(bag: Path, config: RecordConfig | None = None, clock=None):
    """A split bag of the graph's messages (1.2 s of log time, a file per 0.5 s)."""
    messages = sorted(_graph_messages(60), key=lambda m: m[2])
    rec = _write(bag, messages, config or RecordConfig(split_duration=0.5), clock)
    return rec, messages


def _counts(messages) -> dict[str, int]:
    counts = dict.fromkeys(GRAPH_TOPICS, 0)
    for topic, *_ in messages:
        counts[topic] += 1
    return counts


def test_a_bag_is_what_rosbags_reads_topics_types_qos_counts_and_splits(tmp_path):
    from rosbags.rosbag2 import Reader
    bag = tmp_path / 'run'
    rec, messages = _write_bag(bag)
    files = rec.close()
    assert sorted(p.name for p in bag.iterdir()) == \
        ['metadata.yaml', 'run_0.mcap', 'run_1.mcap', 'run_2.mcap']
    assert files == [bag / f'run_{i}.mcap' for i in range(3)]
    with Reader(bag) as reader:                    # the independent reader: metadata.yaml
        assert reader.message_count == len(messages)   # (and every file it lists opened)
        assert reader.start_time == messages[0][2]
        assert reader.duration == messages[-1][2] - messages[0][2] + 1   # rosbags' +1 ns
        by_topic = {c.topic: c for c in reader.connections}
        assert set(by_topic) == set(GRAPH_TOPICS)
        for topic, spec in GRAPH_TOPICS.items():
            conn = by_topic[topic]
            assert conn.msgtype == spec.type_name
            assert conn.msgcount == _counts(messages)[topic], topic
            assert conn.ext.serialization_format == 'cdr'
            (qos,) = conn.ext.offered_qos_profiles
            assert (qos.history.value, qos.depth, qos.reliability.value,
                    qos.durability.value) == (spec.qos.history.value, spec.qos.depth,
                                              spec.qos.reliability.value,
                                              spec.qos.durability.value), topic
            assert conn.msgdef.data                # the schema, from the MCAP files
        read = [(c.topic, t, bytes(d)) for c, t, d in reader.messages()]
    assert [(topic, log_ns) for topic, _, log_ns, _ in messages] == [r[:2] for r in read]
    assert read == [(m.topic, m.log_time_ns, m.data) for m in RecordingReader(bag).messages()]
    meta = yaml_load(bag / 'metadata.yaml')
    assert (meta['version'], meta['storage_identifier']) == (9, 'mcap')
    assert meta['relative_file_paths'] == [p.name for p in files]
    per_file = []
    for path in files:
        with open(path, 'rb') as f:
            per_file.append(make_reader(f).get_summary().statistics.message_count)
    assert [f['message_count'] for f in meta['files']] == per_file
    assert sum(per_file) == len(messages)
    assert 'reliability: best_effort' in (bag / 'metadata.yaml').read_text()   # by name (v9)


def test_one_schema_per_type_in_every_file(tmp_path):
    rec, _ = _write_bag(tmp_path / 'run')
    types = {spec.type_name for spec in GRAPH_TOPICS.values()}
    assert len(types) < len(GRAPH_TOPICS)             # Float64 and others on several topics
    for path in rec.close():
        with open(path, 'rb') as f:
            summary = make_reader(f).get_summary()
        assert sorted(s.name for s in summary.schemas.values()) == sorted(types)
        assert len(summary.channels) == len(GRAPH_TOPICS)


def test_info_reads_a_bag_its_first_file_and_a_bare_file_alike(tmp_path):
    rec, messages = _write_bag(tmp_path / 'run')
    rec.close()
    bare = tmp_path / 'bare.mcap'
    _write(bare, messages).close()
    counts = {t: n for t, n in _counts(messages).items() if n}
    seen = {}
    for target in (tmp_path / 'run', tmp_path / 'run' / 'run_0.mcap',
                   tmp_path / 'run' / 'metadata.yaml', bare):
        info = json.loads(run_cli('info', str(target), '--json').stdout)
        assert info['integrity'] == 'complete' and not info['problems'], target
        assert info['messages'] == len(messages)
        assert {t: e['count'] for t, e in info['topics'].items()} == counts
        seen[target.name] = info
    assert [Path(f).name for f in seen['run']['files']] == \
        [f'run_{i}.mcap' for i in range(3)]
    assert seen['run_0.mcap']['files'] == seen['metadata.yaml']['files'] == \
        seen['run']['files']
    assert len(RecordingReader(tmp_path / 'run' / 'run_1.mcap').files) == 1   # a later part
    assert seen['run']['bag']['version'] == 9
    assert seen['run']['bag']['message_count'] == len(messages)
    assert seen['bare.mcap']['bag'] is None and len(seen['bare.mcap']['files']) == 1
    assert 'metadata version 9' in run_cli('info', str(tmp_path / 'run')).stdout


def test_a_bag_without_metadata_reads_its_files_in_split_order(tmp_path):
    rec, messages = _write_bag(tmp_path / 'run', RecordConfig(split_size=60_000,
                                                              chunk_size=16 * 1024))
    files = rec.close()
    assert len(files) >= 11                        # run_10 sorts after run_9, not run_1
    (tmp_path / 'run' / 'metadata.yaml').unlink()
    reader = RecordingReader(tmp_path / 'run')
    assert reader.files == files
    assert [m.log_time_ns for m in reader.messages()] == [m[2] for m in messages]
    assert any('no metadata.yaml' in p for p in reader.problems)


def test_a_killed_bag_is_read_from_its_files(tmp_path):
    """What a SIGKILL leaves: metadata.yaml of the last split, the open file unfinished."""
    now = [0.0]
    bag = tmp_path / 'run'
    rec, messages = _write_bag(bag, RecordConfig(split_duration=0.5, chunk_interval=0.5),
                               clock=lambda: now[0])
    now[0] = 0.6
    rec.tick()                                     # the open chunk reaches the OS
    meta = yaml_load(bag / 'metadata.yaml')
    assert meta['relative_file_paths'] == ['run_0.mcap', 'run_1.mcap', 'run_2.mcap']
    assert meta['files'][-1]['message_count'] == 0      # as written when run_2 was opened
    info = json.loads(run_cli('info', str(bag), '--json').stdout)
    assert info['integrity'] == 'truncated' and info['messages'] == len(messages)
    assert any(f'counts {meta["message_count"]} messages, the files hold {len(messages)}'
               in p for p in info['problems'])
    rec.close()
    assert yaml_load(bag / 'metadata.yaml')['message_count'] == len(messages)


def yaml_load(path: Path) -> dict:
    import yaml
    return yaml.safe_load(path.read_text())['rosbag2_bagfile_information']


def test_the_record_nodes_default_is_a_bag_named_as_rosbag2_names_its_own():
    import datetime
    from valve_twin.io.mcap_writer import is_bag
    from valve_twin.nodes.record_node import default_path
    path = default_path(datetime.datetime(2026, 3, 4, 5, 6, 7))
    assert path == 'valve_twin_2026_03_04-05_06_07' and is_bag(path)


def test_a_bag_is_never_overwritten(tmp_path):
    (tmp_path / 'old').mkdir()
    with pytest.raises(RecordingError, match='it exists'):
        McapRecorder(tmp_path / 'old')
    proc = run_cli('record', str(tmp_path / 'old'), check=False)
    assert proc.returncode == 2 and 'the bag exists' in proc.stderr
    assert list((tmp_path / 'old').iterdir()) == []


def test_view_shows_every_sample_of_a_split_bag(tmp_path):
    rec, messages = _write_bag(tmp_path / 'run')
    rec.close()
    proc = run_cli('view', str(tmp_path / 'run'), '--rerun', f'save:{tmp_path / "run.rrd"}',
                   '--json')
    shown = json.loads(proc.stdout)
    assert shown['samples'] == 400 * sum(1 for m in messages if m[0] == TELEMETRY)
    assert shown['integrity'] == 'complete' and not shown['problems']
    assert (tmp_path / 'run.rrd').stat().st_size > 0
