"""Record node: the graph's topics, as published (serialized CDR), into a rosbag2 bag of MCAP.

`path` is the bag directory (NAME/NAME_0.mcap, NAME_1.mcap when split, metadata.yaml), or
one bare MCAP file when it ends in `.mcap` (see valve_twin/io/mcap_writer.py).

Subscribes raw (no deserialisation) to `topics` (default: every topic of the graph, with
the QoS its publisher offers: telemetry reliable keep-last 200, the alarm transient-local,
...); a topic outside the graph is picked up when a publisher appears, with its QoS.
Writes `log_time` = `publish_time` = receive time [ns]: wall time, or with `use_sim_time`
(`record --sim-time`, as `ros2 bag record --use-sim-time`) the time of the last /clock
message (the sim's, one per chunk; 0 before the first); the events executor it spins for
speed does not hand over the DDS source timestamp. On SIGINT/SIGTERM
the file is finished (summary, footer) and the bag's metadata.yaml written; after SIGKILL
or power loss it is readable up to the last complete chunk (`valve-twin info` recovers it;
metadata.yaml is then that of the last split or the start). A write error (disk full, file
size limit) stops the node with status 1 and a message; what was written stays readable.
What it lost itself it reports: a stalled recorder drops samples rather than hold up
their publishers, and its status ('valve_record: status' on /diagnostics, and its last
line on stderr) counts the gaps in the recorded /valve/telemetry and the samples missing.
Parameters: every field of RecordConfig (read at start).
"""

from __future__ import annotations

import copy
import datetime
import signal
import sys
import time

from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from std_msgs.msg import Float64MultiArray

from valve_twin.contract import (GLOBAL_TOPICS, in_namespace, NODE_RECORD, status_name,
                                 STATUS_RECORD, T)
from valve_twin.errors import RecordingError
from valve_twin.io.log_config import RecordConfig
from valve_twin.io.mcap_writer import ChannelSpec, McapRecorder
from valve_twin.io.msg_definitions import schema_text, SchemaError
from valve_twin.nodes._convert import telemetry_array
from valve_twin.nodes._qos_yaml import qos_to_yaml
from valve_twin.nodes._ros_params import DataclassParameters
from valve_twin.nodes._spin import run_node, NodeStopRequest
from valve_twin.nodes.graph_topics import (DEFAULT_QOS, DIAGNOSTICS, FOREIGN_QOS, GRAPH_TOPICS,
                                           message_class, TELEMETRY)

DISCOVERY_PERIOD = 1.0       # [s] wall: look for requested topics not yet subscribed
READER_DEPTH = 1000          # messages queued per topic before the recorder takes them
STATUS_PERIOD = 1.0          # [s] wall: chunk/fsync timer and /diagnostics status


def default_path(now: datetime.datetime | None = None) -> str:
    """The bag directory valve_twin_<date>-<time> (local time), as rosbag2 names its bags."""
    return (now or datetime.datetime.now()).strftime('valve_twin_%Y_%m_%d-%H_%M_%S')


class RecordNode(Node):
    """Records topics to a bag (or one MCAP file, or a split series); see the module."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_RECORD, **kwargs)
        self.config_params = DataclassParameters(self, RecordConfig(), read_only=True)
        cfg = self.config_params.current
        ns = self.get_namespace()              # the graph's topics of the twin it is in
        self._known = {in_namespace(t, ns): spec for t, spec in GRAPH_TOPICS.items()}
        self._telemetry = in_namespace(TELEMETRY, ns)
        self._sim_time = bool(self.get_parameter('use_sim_time').value)   # log on /clock
        self.wanted = cfg.topic_list() or list(self._known)
        try:
            self.recorder = McapRecorder(cfg.path or default_path(), cfg)
        except RecordingError as exc:
            raise NodeStopRequest(str(exc)) from exc
        try:
            self._start(cfg)
        except BaseException:              # e.g. Ctrl-C while starting: finish the file
            self.recorder.close()
            raise

    def _start(self, cfg: RecordConfig) -> None:
        """Subscriptions, timers, status publisher."""
        self.counts: dict[str, int] = {}
        self._subscribed: dict[str, object] = {}
        self._pending_channels: dict[str, tuple[str, QoSProfile]] = {}
        self._warned: set[str] = set()
        self._started = time.monotonic()
        self._cpu_mark: tuple[float, float] | None = None    # (wall, CPU) at the 1st message
        self.telemetry_gaps = 0         # places where recorded telemetry skips samples
        self.telemetry_lost = 0         # samples missing there
        self._telemetry_last: float | None = None
        self._telemetry_dt = 0.0
        self.pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS, DEFAULT_QOS)
        self._subscribe_known()
        wall = Clock(clock_type=ClockType.STEADY_TIME)   # chunks, fsync and status on wall
        self.create_timer(DISCOVERY_PERIOD, self._discover, clock=wall)   # time, sim time
        self.create_timer(STATUS_PERIOD, self._tick, clock=wall)          # or not
        self.get_logger().info(f'recording {len(self.wanted)} topic(s) to '
                               f'{self.recorder.target}')

    # -- subscriptions -------------------------------------------------------------------
    def _subscribe_known(self) -> None:
        """Subscribe at once to the graph's topics, of this twin or of a twin in another
        namespace (NS/valve/telemetry is a telemetry topic), so that nothing they publish
        after the recorder started is missed; other topics wait for their publisher."""
        for topic in self.wanted:
            spec = self._known.get(topic) or next(
                (spec for name, spec in GRAPH_TOPICS.items()
                 if name not in GLOBAL_TOPICS and topic.endswith(name)), None)
            if spec is not None:
                self._subscribe(topic, spec.type_name, spec.qos)

    def _discover(self) -> None:
        missing = [t for t in self.wanted if t not in self._subscribed]
        if not missing:
            return
        types = dict(self.get_topic_names_and_types())
        for topic in missing:            # (a subscriber alone does not tell the QoS to use)
            if topic in types and types[topic] and self.get_publishers_info_by_topic(topic):
                self._subscribe(topic, types[topic][0], self._offered_qos(topic))

    def _offered_qos(self, topic: str) -> QoSProfile:
        """What every publisher of topic can serve: best effort if any offers only that,
        transient-local if all keep history for late joiners."""
        infos = self.get_publishers_info_by_topic(topic)
        qos = copy.copy(FOREIGN_QOS)
        if any(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for i in infos):
            qos.reliability = ReliabilityPolicy.BEST_EFFORT
        if infos and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                         for i in infos):
            qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
        return qos

    def _subscribe(self, topic: str, type_name: str, qos: QoSProfile) -> None:
        try:
            msg_type = message_class(type_name)
        except (ImportError, AttributeError, ValueError):
            self._warn_once(topic, f'not recording {topic}: its type {type_name} is not '
                            'installed')
            return
        self._pending_channels[topic] = (type_name, qos)
        self.counts[topic] = 0
        deep = copy.copy(qos)         # the reader's queue, not the offer: a chunk's burst of
        deep.depth = max(qos.depth, READER_DEPTH)  # best-effort scalars must all fit
        self._subscribed[topic] = self.create_subscription(
            msg_type, topic, lambda data, t=topic: self._on_message(t, data), deep, raw=True)

    def _warn_once(self, key: str, text: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.get_logger().warning(text)

    def _register(self, topic: str) -> None:
        """The channel goes into the file with its first message (publishers known by then:
        the type hash for the metadata)."""
        type_name, qos = self._pending_channels.pop(topic)
        metadata = {'offered_qos_profiles': qos_to_yaml(qos)}
        infos = self.get_publishers_info_by_topic(topic)
        if infos:
            metadata['topic_type_hash'] = str(infos[0].topic_type_hash)
        try:
            schema = schema_text(type_name)
        except SchemaError as exc:
            self._warn_once(topic, f'{topic}: {exc}; its schema record is left empty')
            schema = ''
        self.recorder.add_channel(ChannelSpec(topic, type_name, schema, metadata))

    # -- writing -------------------------------------------------------------------------
    def _on_message(self, topic: str, data: bytes) -> None:
        now = self.get_clock().now().nanoseconds if self._sim_time else time.time_ns()
        if self._cpu_mark is None:
            self._cpu_mark = (time.monotonic(), time.process_time())
        try:
            if topic in self._pending_channels:
                self._register(topic)
            self.recorder.write(topic, data, now, now)
        except RecordingError as exc:
            raise NodeStopRequest(f'recording stopped: {exc}') from exc
        self.counts[topic] += 1
        if topic == self._telemetry:        # its continuity is checked (samples lost here)
            self._check_continuity(data)

    def _check_continuity(self, data: bytes) -> None:
        """Count the telemetry this recorder lost (a stall of its own: the sim does not
        wait for it): blocks whose first sample is not one sample period after the
        previous block's last."""
        block = telemetry_array(deserialize_message(data, Float64MultiArray))
        if block.shape[0] == 0:
            return
        if block.shape[0] > 1:
            self._telemetry_dt = float(block[1, T] - block[0, T])
        last, dt = self._telemetry_last, self._telemetry_dt
        if last is not None and dt > 0:
            missing = int(round((float(block[0, T]) - last) / dt)) - 1
            if missing > 0:
                self.telemetry_gaps += 1
                self.telemetry_lost += missing
        self._telemetry_last = float(block[-1, T])

    def _tick(self) -> None:
        try:
            self.recorder.tick()
        except RecordingError as exc:
            raise NodeStopRequest(f'recording stopped: {exc}') from exc
        self._publish_status()

    def _publish_status(self) -> None:
        wall = time.monotonic() - self._started
        rec = self.recorder
        now, cpu = time.monotonic(), time.process_time()
        mark = self._cpu_mark or (now, cpu)
        cpu_percent = 100.0 * (cpu - mark[1]) / max(now - mark[0], 1e-9)
        values = {'file': str(rec.files[-1]), 'messages': str(rec.messages),
                  'cpu_percent': f'{cpu_percent:.1f}',    # of one core, since the 1st message
                  'bytes': str(rec.bytes_written),
                  'messages_per_s': f'{rec.messages / wall:.1f}' if wall > 0 else '0',
                  'telemetry_gaps': str(self.telemetry_gaps),
                  'telemetry_samples_lost': str(self.telemetry_lost),
                  **{f'count {t}': str(n) for t, n in self.counts.items()}}
        missing = [t for t in self.wanted if t not in self._subscribed]
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if missing else DiagnosticStatus.OK,
            name=status_name(STATUS_RECORD, self.get_namespace()),
            hardware_id=self.get_fully_qualified_name(),
            message=f'waiting for {", ".join(missing)}' if missing else 'recording')
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        if self.telemetry_gaps:
            status.level = DiagnosticStatus.WARN
            status.message = (f'lost {self.telemetry_lost} telemetry samples in '
                              f'{self.telemetry_gaps} gaps')
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pub_diag.publish(msg)

    def destroy_node(self) -> None:
        """Finish the file (summary and footer) and the bag's metadata, then leave the graph
        (once)."""
        rec = self.recorder        # (print: after Ctrl-C the context, and /rosout, is gone)
        if getattr(self, '_finished', False):
            return
        self._finished = True
        try:                                   # the final counts, for `up`'s summary
            self._publish_status()
            self.pub_diag.wait_for_all_acked(Duration(seconds=0.5))
        except Exception:                      # noqa: BLE001 (the graph may be gone)
            pass
        try:
            files = rec.close()
            where = f'the bag {rec.bag} ({", ".join(p.name for p in files)})' \
                if rec.bag is not None else ', '.join(map(str, files))
            print(f'valve_twin record: {rec.messages} messages, {rec.bytes_written} bytes in '
                  f'{where}; telemetry: {self.telemetry_lost} samples '
                  f'lost in {self.telemetry_gaps} gaps', file=sys.stderr)
        except RecordingError as exc:
            print(f'valve_twin record: could not finish the recording: {exc}', file=sys.stderr)
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Entry point of `ros2 run valve_twin record` and `valve-twin record`."""
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)   # a file size limit: an error, not death
    return run_node(RecordNode, list(sys.argv if args is None else args), doc=__doc__,
                    name='record', events=True)


if __name__ == '__main__':
    sys.exit(main())
