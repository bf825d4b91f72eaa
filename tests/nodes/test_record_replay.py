"""The record and replay nodes as processes: DDS round trip, SIGKILL, full disk, timing,
and the monitor's alarms from a replay of the sample recording."""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from mcap_ros2.decoder import DecoderFactory

from conftest import ChildStderr, REPO, ros_domain, run_cli
from valve_twin.contract import CHATTER, CLOCK, DIAGNOSTICS, FLOW_RATE, TELEMETRY
from valve_twin.io.mcap_reader import RecordingReader

VALVE_TWIN = [sys.executable, '-m', 'valve_twin.cli']
pytestmark = pytest.mark.xdist_group('live_graph')   # real-time graphs: one at a time
SAMPLE = REPO / 'recordings' / 'sample_chatter.mcap'


def _env(domain: int) -> dict[str, str]:
    return {**os.environ, 'ROS_DOMAIN_ID': str(domain)}


def _domain(offset: int) -> int:
    return ros_domain(8 + offset)                # 8-16


def _start(args: list[str], domain: int, **kwargs) -> subprocess.Popen:
    return subprocess.Popen(VALVE_TWIN + args, cwd=REPO, env=_env(domain),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kwargs)


def _telemetry(path) -> np.ndarray:
    reader = RecordingReader(path)
    msgs = list(reader.messages(['/valve/telemetry']))
    decode = DecoderFactory().decoder_for('cdr', reader.schemas['std_msgs/msg/Float64MultiArray'])
    return np.concatenate([np.asarray(decode(m.data).data).reshape(-1, 5) for m in msgs])


def _wait_for_file(path, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while not path.exists() and time.monotonic() < deadline:
        time.sleep(0.1)


class _RecorderStatus:
    """The record node's own counts, as it publishes them on /diagnostics
    ('valve_record: status', once a second): what a test waits on before it stops it."""

    def __init__(self, context) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        self.values: dict[str, str] = {}
        self._node = rclpy.create_node('recorder_status_listener', context=context)
        self._node.create_subscription(DiagnosticArray, DIAGNOSTICS, self._on_status, 10)
        self._executor = SingleThreadedExecutor(context=context)
        self._executor.add_node(self._node)

    def _on_status(self, msg) -> None:
        for status in msg.status:
            if status.name == 'valve_record: status':
                self.values = {kv.key: kv.value for kv in status.values}

    def count(self, topic: str) -> int:
        return int(self.values.get(f'count {topic}', 0))

    def wait_until(self, done, timeout: float = 120.0) -> None:
        """Spin until done(self) holds (a hang guard of `timeout` seconds)."""
        deadline = time.monotonic() + timeout
        while not done(self):
            assert time.monotonic() < deadline, f'recorder status never got there: {self.values}'
            self._executor.spin_once(timeout_sec=0.1)

    def close(self) -> None:
        self._executor.shutdown()
        self._node.destroy_node()


def test_replayed_sample_recorded_again_is_the_same_data(tmp_path, context):
    """sample -> replay node -> DDS -> record node -> bag: every telemetry sample back, and
    the bag is what rosbags reads: the topics with their types, QoS and counts."""
    domain = context.get_domain_id()
    topics = (TELEMETRY, FLOW_RATE, CLOCK, CHATTER)
    original = json.loads(run_cli('info', str(SAMPLE), '--json').stdout)
    out = tmp_path / 'again'
    status = _RecorderStatus(context)
    recorder = _start(['record', str(out)], domain)
    _wait_for_file(out)
    replay = _start(['replay', str(SAMPLE), '--wait-subscribers', '1'], domain)
    _, err = replay.communicate(timeout=60)
    assert replay.returncode == 0, err
    status.wait_until(lambda s: all(s.count(t) >= original['topics'][t]['count']
                                    for t in topics))     # the recorder has taken them all
    status.close()
    recorder.send_signal(signal.SIGINT)
    _, err = recorder.communicate(timeout=30)
    assert recorder.returncode == 0, err
    assert 'Traceback' not in err
    np.testing.assert_array_equal(_telemetry(out), _telemetry(SAMPLE))
    info = json.loads(run_cli('info', str(out), '--json').stdout)
    assert info['integrity'] == 'complete'
    for topic in topics:
        assert info['topics'][topic]['count'] == original['topics'][topic]['count'], topic
    # paced by the log times, not dumped at once (a load can stretch a replay and bunch
    # what was late; how close it keeps the timing is bench/replay_timing.py's)
    rate = info['topics'][TELEMETRY]['rate_hz']
    assert rate < 2.0 * original['topics'][TELEMETRY]['rate_hz']
    _assert_rosbags_reads(out, info)


def _assert_rosbags_reads(bag, info: dict) -> None:
    """The independent reader agrees with `valve-twin info` on a bag the node recorded:
    topics, types, counts, and the QoS each graph topic is offered with."""
    from rosbags.rosbag2 import Reader
    from valve_twin.nodes.graph_topics import GRAPH_TOPICS
    assert sorted(p.name for p in bag.iterdir()) == ['again_0.mcap', 'metadata.yaml']
    with Reader(bag) as reader:
        conns = {c.topic: c for c in reader.connections}
        assert {t: (c.msgtype, c.msgcount) for t, c in conns.items()} == \
            {t: (e['type'], e['count']) for t, e in info['topics'].items()}
        assert reader.message_count == info['messages']
        assert sum(1 for _ in reader.messages()) == info['messages']
    for topic, conn in conns.items():
        if topic in GRAPH_TOPICS:
            (qos,) = conn.ext.offered_qos_profiles
            want = GRAPH_TOPICS[topic].qos
            assert (qos.reliability.value, qos.durability.value, qos.depth) == \
                (want.reliability.value, want.durability.value, want.depth), topic
        assert conn.digest.startswith('RIHS01_'), topic


def test_a_killed_recorder_loses_at_most_its_open_chunk(tmp_path, context):
    """A killed recorder leaves a bag whose metadata.yaml lists its file (the counts of the
    start); info and replay read the messages from the file."""
    domain = context.get_domain_id()
    out = tmp_path / 'killed'
    status = _RecorderStatus(context)
    recorder = _start(['record', str(out), '--chunk-size', str(16 * 1024 * 1024),
                       '--ros-args', '-p', 'chunk_interval:=0.5'], domain)   # time bounds it
    _wait_for_file(out)
    replay = _start(['replay', str(SAMPLE), '--loop', '--wait-subscribers', '1'], domain)
    status.wait_until(lambda s: int(s.values.get('messages', 0)) > 10_000)   # ~2 s recorded
    status.close()
    killed_at = time.time_ns()
    recorder.kill()
    recorder.wait()
    replay.send_signal(signal.SIGINT)
    replay.communicate(timeout=30)
    reader = RecordingReader(out)
    msgs = list(reader.messages())
    assert reader.integrity == 'truncated' and len(msgs) > 1000
    assert reader.files == [out / 'killed_0.mcap'] and reader.layout.metadata is not None
    # the open chunk is at most chunk_interval (0.5 s) old: everything before is on disk
    assert killed_at - msgs[-1].log_time_ns < 1.0e9
    proc = run_cli('info', str(out))
    assert 'truncated' in proc.stdout and 'Traceback' not in proc.stderr
    played = subprocess.run(VALVE_TWIN + ['replay', str(out), '--delay', '0', '--rate', '5'],
                            cwd=REPO, env=_env(domain), capture_output=True, text=True,
                            timeout=60)
    assert played.returncode == 0, played.stderr
    assert 'truncated' in played.stderr and f'{len(msgs)} messages published' in played.stderr


def write_command_recording(path, count: int, period_s: float, config=None) -> list:
    """A recording of `count` /dyno/flow_rate commands (data = their index), period_s apart;
    its files."""
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64
    from valve_twin.io.mcap_writer import ChannelSpec, McapRecorder
    from valve_twin.io.msg_definitions import schema_text
    rec = McapRecorder(path, config)
    rec.add_channel(ChannelSpec('/dyno/flow_rate', 'std_msgs/msg/Float64',
                                schema_text('std_msgs/msg/Float64')))
    t0 = 1_797_210_000_123_456_896          # ns since the epoch; as a float it rounds up
    for i in range(count):
        rec.write('/dyno/flow_rate', serialize_message(Float64(data=float(i))),
                  t0 + i * int(period_s * 1e9), t0)
    return rec.close()


def test_replay_plays_a_split_bag_in_order(tmp_path):
    """A bag of three files, given as its directory or its first file: every message, in
    order (the data are the indexes: a file out of order would show)."""
    from valve_twin.io.log_config import RecordConfig
    bag = tmp_path / 'commands'
    files = write_command_recording(bag, 300, 0.01, RecordConfig(split_duration=1.0))
    assert [p.name for p in files] == [f'commands_{i}.mcap' for i in range(3)]
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64
    values = [deserialize_message(m.data, Float64).data
              for m in RecordingReader(files[0]).messages()]
    assert values == list(range(300))
    for target in (bag, files[0]):
        played = subprocess.run(VALVE_TWIN + ['replay', str(target), '--delay', '0',
                                              '--rate', '20'],
                                cwd=REPO, env=_env(_domain(4)), capture_output=True,
                                text=True, timeout=60)
        assert played.returncode == 0, played.stderr
        assert 'playing 300 messages' in played.stderr
        assert '300 messages published' in played.stderr


def _limit_file_size():
    resource.setrlimit(resource.RLIMIT_FSIZE, (150_000, 150_000))


def test_a_full_disk_stops_the_recorder_with_a_message_and_a_readable_file(tmp_path):
    domain = _domain(3)
    out = tmp_path / 'full.mcap'
    recorder = _start(['record', str(out), '--chunk-size', '16384'], domain,
                      preexec_fn=_limit_file_size)
    _wait_for_file(out)
    replay = _start(['replay', str(SAMPLE), '--loop', '--wait-subscribers', '1'], domain)
    _, err = recorder.communicate(timeout=60)
    replay.send_signal(signal.SIGINT)
    replay.communicate(timeout=30)
    assert recorder.returncode == 1, err
    assert 'recording stopped' in err and 'File too large' in err and 'Traceback' not in err
    reader = RecordingReader(out)
    assert sum(1 for _ in reader.messages()) > 100 and reader.integrity == 'truncated'


def test_bad_paths_and_options_are_refused_clearly(tmp_path):
    proc = run_cli('record', '/proc/no/such/dir/x.mcap', check=False, timeout=60)
    assert proc.returncode == 2 and 'cannot write in /proc' in proc.stderr
    proc = run_cli('record', str(tmp_path / 'x.mcap'), '--compression', 'rar', check=False)
    assert proc.returncode == 2
    proc = run_cli('replay', str(tmp_path / 'missing.mcap'), check=False, timeout=60)
    assert proc.returncode == 2 and 'missing.mcap: no recording there' in proc.stderr
    assert 'Traceback' not in proc.stderr
    proc = run_cli('replay', str(SAMPLE), '--rate', '0', check=False)
    assert proc.returncode == 2 and 'rate' in proc.stderr


def test_replay_plays_every_message_in_order_paced_by_the_log_times(tmp_path, context):
    """10 s of 100 Hz flow commands, played back: every message once, in order, spread
    over the recorded span (a load can only slow a replay down, so the lower bound holds
    on a busy machine; how close it keeps the timing is bench/replay_timing.py's)."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Float64
    from valve_twin.nodes.graph_topics import COMMAND_QOS
    path = tmp_path / 'ten.mcap'
    write_command_recording(path, 1001, 0.01)
    node = rclpy.create_node('timing_listener', context=context)
    arrivals = []
    node.create_subscription(Float64, '/dyno/flow_rate',
                             lambda m: arrivals.append((m.data, time.monotonic())), COMMAND_QOS)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    proc = subprocess.Popen(VALVE_TWIN + ['replay', str(path), '--wait-subscribers', '1'],
                            cwd=REPO,
                            env=_env(context.get_domain_id()), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120                   # a hang guard
    while proc.poll() is None and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
    while len(arrivals) < 1001 and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
    node.destroy_node()
    assert proc.returncode == 0, proc.stderr.read()
    index, wall = np.array(arrivals).T
    np.testing.assert_array_equal(index, np.arange(1001))
    assert wall[-1] - wall[0] >= 5.0                    # paced, not dumped at once


def test_the_sample_replayed_raises_its_recorded_alarm():
    from mcap.reader import make_reader
    with open(SAMPLE, 'rb') as f:
        meta = next(m for m in make_reader(f).iter_metadata() if m.name == 'valve_twin')
    expected = json.loads(meta.metadata['alarms'])
    proc = subprocess.run(VALVE_TWIN + ['up', '--json', '--set', 'mass=0.0205', '--replay',
                                        str(SAMPLE), '--domain-id', str(_domain(7))],
                          cwd=REPO, capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr
    alarms = json.loads(proc.stdout)['alarms']
    assert [a['active'] for a in alarms] == [active for _, active in expected]
    assert [a['sim_time_s'] for a in alarms] == pytest.approx([t for t, _ in expected],
                                                              abs=1e-9)


def test_replay_start_offset_and_loop():
    msgs = list(RecordingReader(SAMPLE).messages())
    first = min(m.log_time_ns for m in msgs)
    after = sum(1 for m in msgs if m.log_time_ns >= first + 0.3e9)
    proc = subprocess.run(VALVE_TWIN + ['replay', str(SAMPLE), '--start', '0.3', '--delay', '0'],
                          cwd=REPO, env=_env(_domain(8)), capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0 and f'{after} messages published' in proc.stderr, proc.stderr
    proc = run_cli('replay', str(SAMPLE), '--start', '5', check=False, timeout=60)
    assert proc.returncode == 2 and 'past the end' in proc.stderr
    looping = _start(['replay', str(SAMPLE), '--loop', '--rate', '4', '--delay', '0'],
                     _domain(8))
    stderr = ChildStderr(looping)
    stderr.wait_for('play 3 ', timeout=60)       # looped twice (a log line per play)
    looping.send_signal(signal.SIGINT)
    looping.wait(timeout=30)
    err = stderr.text()
    assert looping.returncode == 0, err
    plays = int(err.split(' play(s)')[0].rsplit(' in ', 1)[1])
    assert plays >= 3, err


def test_a_recording_on_sim_time_has_the_sim_times_as_log_times(tmp_path, context):
    """record --sim-time with the sample replayed (its /clock: sim time 0-0.6 s): every log
    time is a time of that clock, not the wall clock's."""
    out = tmp_path / 'sim_time'
    status = _RecorderStatus(context)
    recorder = _start(['record', str(out), '--sim-time'], context.get_domain_id())
    try:
        _wait_for_file(out)
        replay = _start(['replay', str(SAMPLE), '--wait-subscribers', '1'],
                        context.get_domain_id())
        _, err = replay.communicate(timeout=60)
        assert replay.returncode == 0, err
        expected = sum(1 for m in RecordingReader(SAMPLE).messages() if m.topic == TELEMETRY)
        status.wait_until(lambda s: s.count(TELEMETRY) >= expected)
        status.close()
        recorder.send_signal(signal.SIGINT)
        _, err = recorder.communicate(timeout=30)
    finally:
        if recorder.poll() is None:           # a failed wait: never leave it recording
            recorder.kill()
            recorder.wait()
    assert recorder.returncode == 0, err
    log_times = np.array([m.log_time_ns for m in RecordingReader(out).messages([TELEMETRY])])
    assert log_times.size == expected
    assert 0 <= log_times.min() and log_times.max() <= 0.6e9 + 1
    assert np.all(np.diff(log_times) >= 0)
