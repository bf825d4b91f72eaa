"""Replay node: plays a recording back into the graph with its original timing.

`path`: a rosbag2 bag directory (its files in metadata.yaml's order), an MCAP file (the
first of a split: the whole split) or the base name of a split series.

Reads the recording once to check it (a truncated or damaged file is played as far as it
can be recovered, with a warning), creates one publisher per played topic with the QoS
recorded in the file (the graph's own profile for the graph's topics), waits `delay` s for
subscribers to match, then publishes every message (serialized, as recorded) when its
receive time comes, scaled by `rate`. The recorded /clock is played too, so use_sim_time
nodes follow the recording's sim time. Exits with status 0 at the end (unless `loop`).
Parameters: every field of ReplayConfig (read at start).
"""

from __future__ import annotations

import heapq
import sys
import time
from typing import Iterable, Iterator

from rclpy.duration import Duration
from rclpy.node import Node

from valve_twin.contract import CLOCK, in_namespace, NODE_REPLAY, node_names, TELEMETRY
from valve_twin.errors import RecordingError
from valve_twin.io.log_config import ReplayConfig
from valve_twin.io.mcap_reader import RecordedMessage, RecordingReader
from valve_twin.nodes._qos_yaml import qos_from_yaml
from valve_twin.nodes._ros_params import DataclassParameters
from valve_twin.nodes._spin import run_node, NodeStopRequest
from valve_twin.nodes._subscribers import listeners_lacking
from valve_twin.nodes.graph_topics import FOREIGN_QOS, GRAPH_TOPICS, message_class

ACK_TIMEOUT_S = 2.0
REORDER_WINDOW_NS = 1_000_000_000
TICK = 0.001                 # [s] wall: publishing timer


READ_AT_START = frozenset({'path', 'topics', 'exclude', 'delay', 'clock'})
"""ReplayConfig fields the node reads once; rate, start, loop and the wait change live."""


def in_log_time_order(messages: Iterable[RecordedMessage],
                      window_ns: int = REORDER_WINDOW_NS) -> Iterator[RecordedMessage]:
    """Messages in log-time order, given that the file is in that order up to window_ns
    (a recorder writes in arrival order; several callbacks' worth may interleave)."""
    heap: list[tuple[int, int, RecordedMessage]] = []
    for index, msg in enumerate(messages):
        heapq.heappush(heap, (msg.log_time_ns, index, msg))
        while heap[0][0] < msg.log_time_ns - window_ns:
            yield heapq.heappop(heap)[2]
    while heap:
        yield heapq.heappop(heap)[2]


class ReplayFinished(NodeStopRequest):
    """The recording has been played to its end."""

    def __init__(self, message: str) -> None:
        super().__init__(message, exit_code=0)


class ReplayNode(Node):
    """Publishes a recording's messages on their recorded schedule."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_REPLAY, **kwargs)
        self.config_params = DataclassParameters(self, ReplayConfig(), read_only=READ_AT_START)
        cfg = self.config_params.current
        if not cfg.path:
            raise NodeStopRequest('no recording given (parameter path)', exit_code=2)
        try:
            self.reader = RecordingReader(cfg.path)
            self.plan = self._check()
        except RecordingError as exc:
            raise NodeStopRequest(str(exc), exit_code=2) from exc
        self.publishers_by_topic = {topic: self._publisher(topic) for topic in self.plan}
        self.published = 0
        self.plays = 0
        self._stream: Iterator[RecordedMessage] | None = None
        self._next: RecordedMessage | None = None
        self._start_at = time.monotonic() + cfg.delay
        own = in_namespace(TELEMETRY, self.get_namespace())    # the twin's, not another's
        self._busiest = own if own in self.counts else \
            max(self.counts, key=self.counts.get)      # the topic wait_subscribers watches
        self.create_timer(TICK, self._tick)

    def _check(self) -> dict[str, str]:
        """One pass over the files: the played topics and their types; warn if damaged."""
        cfg = self.config_params.current
        counts: dict[str, int] = {}
        self.types: dict[str, str] = {}
        first = last = None
        for msg in self.reader.messages():
            first = msg.log_time_ns if first is None else min(first, msg.log_time_ns)
            last = msg.log_time_ns if last is None else max(last, msg.log_time_ns)
            if self._selected(msg.topic):
                counts[msg.topic] = counts.get(msg.topic, 0) + 1
                self.types[msg.topic] = msg.type_name
        for problem in self.reader.layout.problems:        # a bag's metadata
            self.get_logger().warning(f'{cfg.path}: {problem}')
        for report in self.reader.reports:
            for problem in report.problems:
                self.get_logger().warning(f'{report.path}: {report.integrity}: {problem}; '
                                          f'playing the {report.messages} messages recovered')
        if not counts:
            raise RecordingError(f'{cfg.path}: no messages to play')
        if first + int(round(cfg.start * 1e9)) > last:
            raise RecordingError(f'{cfg.path}: start = {cfg.start:g} s is past the end of the '
                                 f'recording ({(last - first) * 1e-9:.3f} s)')
        self.first_ns = first
        self.counts = counts
        self.get_logger().info(f'playing {sum(counts.values())} messages on {len(counts)} '
                               f'topics from {cfg.path} at rate {cfg.rate:g}')
        return {topic: self.types[topic] or (GRAPH_TOPICS[topic].type_name
                                             if topic in GRAPH_TOPICS else '')
                for topic in counts}

    def _selected(self, topic: str) -> bool:
        cfg = self.config_params.current
        return cfg.selects(topic) and (cfg.clock == 'true' or topic != CLOCK)

    def _publisher(self, topic: str):
        type_name = self.plan[topic]
        try:
            msg_type = message_class(type_name)
        except (ImportError, AttributeError, ValueError):
            self.get_logger().warning(f'not playing {topic}: type {type_name!r} not installed')
            return None
        if topic in GRAPH_TOPICS:
            qos = GRAPH_TOPICS[topic].qos
        else:
            qos = qos_from_yaml(self.reader.channels[topic].metadata.get(
                'offered_qos_profiles', ''), FOREIGN_QOS)
        return self.create_publisher(msg_type, topic, qos)

    # -- playing -------------------------------------------------------------------------
    def _restart(self) -> None:
        cfg = self.config_params.current
        self.plays += 1
        if self.plays > 1:
            self.get_logger().info(f'play {self.plays} (looping) from {cfg.start:g} s')
        self._rec0 = self.first_ns + int(round(cfg.start * 1e9))   # integers: a float
        self._stream = in_log_time_order(                           # ns since the epoch
            m for m in self.reader.messages(self.plan)              # is off by up to 256
            if m.log_time_ns >= self._rec0)
        self._next = next(self._stream, None)
        self._wall0 = time.monotonic()

    def _waiting(self, now: float, cfg: ReplayConfig) -> bool:
        lacking = listeners_lacking(self, self.publishers_by_topic.get(self._busiest),
                                    cfg.wait_subscribers, node_names(cfg.wait_nodes))
        if not lacking:
            return False
        if now - self._start_at < cfg.wait_timeout:
            return True
        for text in lacking:
            self.get_logger().warning(f'starting with {self._busiest} {text}')
        return False

    def _tick(self) -> None:
        now = time.monotonic()
        if now < self._start_at:
            return
        cfg = self.config_params.current
        if self._stream is None:
            if self._waiting(now, cfg):
                return
            self._restart()
        due_ns = self._rec0 + int((now - self._wall0) * cfg.rate * 1e9)
        while self._next is not None and self._next.log_time_ns <= due_ns:
            pub = self.publishers_by_topic.get(self._next.topic)
            if pub is not None:
                pub.publish(self._next.data)
                self.published += 1
            self._next = next(self._stream, None)
        if self._next is None:
            if cfg.loop == 'true':
                self._restart()
                return
            for pub in self.publishers_by_topic.values():    # a reliable subscriber gets
                if pub is not None:                          # the last messages before we go
                    pub.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S))
            raise ReplayFinished(f'replay finished: {self.published} messages published')

    def destroy_node(self) -> None:
        """Say how far the replay got (after Ctrl-C too)."""
        if getattr(self, '_stream', None) is not None:   # playing (not for a half-built
            #                                              node; between two plays too)
            print(f'valve_twin replay: stopped after {self.published} messages published in '
                  f'{self.plays} play(s)', file=sys.stderr)
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Entry point of `ros2 run valve_twin replay` and `valve-twin replay`."""
    return run_node(ReplayNode, list(sys.argv if args is None else args), doc=__doc__,
                    name='replay')


if __name__ == '__main__':
    sys.exit(main())
