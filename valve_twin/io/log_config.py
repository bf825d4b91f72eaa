"""Settings of the recorder, the replay node and the viz node (their ROS parameters), SI units.

Pure module: declared once here, with units, bounds and meaning; the record, replay and
viz nodes declare them as ROS parameters from these dataclasses, the CLI maps its flags onto
them.
"""

from __future__ import annotations

import dataclasses

from valve_twin.core.params import CheckedFields, checked_node_names, param_field
from valve_twin.errors import ParameterError
from valve_twin.io.rerun_sinks import parse_sink, SinkError

LOGS = 'choice: docs/recording.md'
VIEWS = 'choice: docs/views.md'
KIB = 1024


@dataclasses.dataclass(frozen=True)
class RecordConfig(CheckedFields):
    """How the recorder writes MCAP (rosbag2 layout: profile ros2, ros2msg schemas, CDR)."""

    path: str = param_field('', '', '', LOGS, "output bag directory (NAME/NAME_0.mcap ..., "
                            "metadata.yaml), or one bare file if it ends in .mcap; '' = "
                            'the bag valve_twin_<date>-<time> in the working directory; '
                            'never overwritten', text=True)
    topics: str = param_field('', '', '', LOGS, "comma-separated topics; '' = every topic of "
                              'the graph', text=True)
    compression: str = param_field('zstd', '', '', LOGS, 'chunk compression',
                                   choices=('zstd', 'lz4', 'none'))
    chunk_size: float = param_field(
        128 * KIB, 'B', '', LOGS, 'uncompressed chunk size: what a crash can lose at most',
        min=4 * KIB, max=16 * KIB * KIB)
    chunk_interval: float = param_field(
        1.0, 's', '', LOGS, 'a chunk is closed at least this often (wall time): a crash loses '
        'at most this much of a slow stream', min=0.01, max=3600.0)
    fsync_interval: float = param_field(
        1.0, 's', '', LOGS, 'closed chunks are forced to disk at least this often (power '
        'loss); 0 = leave it to the OS', min=0.0, max=3600.0)
    split_size: float = param_field(
        0.0, 'B', '', LOGS, 'start the next file NAME_<n>.mcap after this many bytes; 0 = off',
        min=0.0, max=1e15)
    split_duration: float = param_field(
        0.0, 's', '', LOGS, 'start a new file after this much recorded (log) time; 0 = off',
        min=0.0, max=1e9)


    def topic_list(self) -> list[str]:
        """The topics asked for ([] = all of the graph's)."""
        return [t.strip() for t in self.topics.split(',') if t.strip()]


@dataclasses.dataclass(frozen=True)
class ReplayConfig(CheckedFields):
    """How the replay node plays a recording back."""

    path: str = param_field('', '', '', LOGS, 'the recording: a bag directory or a .mcap '
                            'file (the first of a split names the split)', text=True)
    rate: float = param_field(1.0, '', '', LOGS, 'playback speed: recorded seconds per wall '
                              'second', min=0.0, max=1000.0, min_open=True)
    start: float = param_field(0.0, 's', '', LOGS, 'skip this much of the recording (log time '
                               'from its first message)', min=0.0, max=1e9)
    loop: str = param_field('false', '', '', LOGS, 'play again from the start when done',
                            choices=('true', 'false'))
    topics: str = param_field('', '', '', LOGS, "comma-separated topics to play; '' = all",
                              text=True)
    exclude: str = param_field('', '', '', LOGS, 'comma-separated topics not to play',
                               text=True)
    delay: float = param_field(1.0, 's', '', LOGS, 'wait this long (wall) after creating the '
                               'publishers, so subscribers match before the first message',
                               min=0.0, max=3600.0)
    wait_subscribers: float = param_field(
        0.0, '', '', LOGS, 'after the delay, hold the start until this many subscribers match '
        "on the twin's valve/telemetry (else the busiest played topic; DDS discovery between "
        'processes that start together can take seconds)', min=0.0, max=1000.0)
    wait_nodes: str = param_field(
        '', '', '', LOGS, 'after the delay, hold the start until these nodes subscribe to '
        "that topic (comma-separated; a relative name is in the replay's namespace)", text=True)
    wait_timeout: float = param_field(30.0, 's', '', LOGS, 'start anyway after this long',
                                      min=0.0, max=3600.0)
    clock: str = param_field('true', '', '', LOGS, 'publish /clock (the recorded sim time) so '
                             'use_sim_time nodes follow the replay', choices=('true', 'false'))

    def __post_init__(self) -> None:
        super().__post_init__()
        checked_node_names(self.wait_nodes, 'wait_nodes')

    def selects(self, topic: str) -> bool:
        """Whether topic is played (include list, then exclude list)."""
        include = [t.strip() for t in self.topics.split(',') if t.strip()]
        exclude = [t.strip() for t in self.exclude.split(',') if t.strip()]
        return (not include or topic in include) and topic not in exclude


@dataclasses.dataclass(frozen=True)
class VizConfig(CheckedFields):
    """How the viz node logs the graph to Rerun (valve_twin/io/rerun_views.py)."""

    sink: str = param_field('spawn', '', '', VIEWS, 'none, save:PATH.rrd, spawn, connect[:URL] '
                            'or serve[:PORT] (gRPC on 127.0.0.1)', text=True)
    memory_limit: str = param_field(
        '1GiB', '', '', VIEWS, "the viewer's (spawn) or the server's (serve) memory limit: "
        'the oldest data are dropped beyond it', text=True)
    phase_window: float = param_field(0.02, 's', '', VIEWS, 'phase portrait: trailing window '
                                      '(sim time)', min=0.001, max=10.0)
    phase_period: float = param_field(0.05, 's', '', VIEWS, 'phase portrait: redrawn every '
                                      '(sim time)', min=0.001, max=10.0)
    spectrum_window: float = param_field(0.1, 's', '', VIEWS, 'spectrum of x: window (sim time)',
                                         min=0.005, max=10.0)
    spectrum_period: float = param_field(0.1, 's', '', VIEWS, 'spectrum of x: every (sim time)',
                                         min=0.001, max=10.0)
    overview_hz: float = param_field(
        1000.0, 'Hz', '', VIEWS, 'series: the min and max of each 1/overview_hz of sim time '
        '(keeps a long run within the viewer memory); 0 = every sample', min=0.0, max=1e6)
    recent_window: float = param_field(
        0.05, 's', '', VIEWS, 'while decimating: the lift over this trailing window at full '
        'rate, replaced every spectrum_period (sim time)', min=0.001, max=1.0)

    def __post_init__(self) -> None:
        super().__post_init__()
        try:
            parse_sink(self.sink)
        except SinkError as exc:
            raise ParameterError(f'sink: {exc}') from None
