"""Write serialized ROS 2 messages as a rosbag2 bag of MCAP files, crash-safe (pure: no rclpy).

Layout: a PATH without the `.mcap` suffix is a bag directory, as `ros2 bag record -o PATH`
makes it: PATH/NAME_0.mcap (NAME = PATH's last part), NAME_1.mcap, ... when split, and
PATH/metadata.yaml (rosbag2's version 9, see bag_metadata.py), written when the bag is
opened, rewritten at each split and when it is closed. A PATH ending in `.mcap` is one bare
MCAP file (split: PATH's stem + `_<i>.mcap` beside it, no metadata.yaml).

Each file: profile `ros2`, one schema per message type (encoding `ros2msg`), channels with
message encoding `cdr`, `log_time` and `publish_time` as the caller gives them [ns since
the epoch] (the record node: both the receive time, see docs/recording.md). Channel
metadata: the offered QoS as rosbag2's version-8 YAML (integer enums; no `rosbag2`
metadata record, so rosbag2 reads it as version 8, which a file cut short by a crash must
also parse as) and the type hash when known.

Crash safety: messages collect in a chunk (compressed when closed); a closed chunk goes
straight to the OS (an unbuffered file), so a killed process loses at most the open chunk,
which is closed when it reaches `chunk_size` bytes or is `chunk_interval` s old; closed
chunks are fsync'ed every `fsync_interval` s against power loss. A killed bag keeps the
metadata.yaml of its last split (or of its start): it lists every file but the counts of
the last, whose MCAP file has no footer; the readers recover the messages from the files.
A write error (disk full, file size limit, a vanished disk) raises RecordingError once,
naming the file; what was written before stays readable up to the last complete chunk.
"""

from __future__ import annotations

import dataclasses
import os
import time
from pathlib import Path
from typing import Callable

from mcap.writer import CompressionType, Writer

from valve_twin import __version__
from valve_twin.errors import RecordingError
from valve_twin.io.bag_metadata import (FileStats, METADATA, metadata_text, TopicEntry,
                                        write_metadata)
from valve_twin.io.log_config import RecordConfig

LIBRARY = f'valve_twin {__version__} (mcap python writer)'
COMPRESSION = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
               'none': CompressionType.NONE}


class _UnbufferedFile:
    """What mcap's Writer writes to: every write reaches the OS at once; bytes counted."""

    def __init__(self, path: Path) -> None:
        self._raw = open(path, 'xb', buffering=0)   # never overwrite a recording
        self.size = 0

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        while view:
            n = self._raw.write(view)
            view = view[n:]
        self.size += len(data)
        return len(data)

    def tell(self) -> int:
        return self.size

    def flush(self) -> None:
        pass

    def fsync(self) -> None:
        os.fsync(self._raw.fileno())

    def close(self) -> None:
        self._raw.close()


@dataclasses.dataclass(frozen=True)
class ChannelSpec:
    """One topic as written: its type ('std_msgs/msg/Float64'), schema text, metadata."""

    topic: str
    type_name: str
    schema: str
    metadata: dict[str, str] = dataclasses.field(default_factory=dict)


def is_bag(path: str | Path) -> bool:
    """Whether a recording at path is written as a bag directory (no `.mcap` suffix)."""
    return Path(path).suffix.lower() != '.mcap'


def split_paths(path: Path, index: int, split: bool) -> Path:
    """The file a recording writes: for a bag directory PATH, PATH/NAME_<index>.mcap;
    for a bare file PATH, PATH itself or, split, PATH's stem + `_<index>.mcap`."""
    if is_bag(path):
        return path / f'{path.name}_{index}.mcap'
    return path.with_name(f'{path.stem}_{index}{path.suffix}') if split else path


class McapRecorder:
    """Writes messages of registered channels into a bag directory or a bare file; rotates
    files when split; see the module. `bag` is the bag directory (None: a bare file).

    `clock` is the wall clock for the chunk and fsync intervals [s] (injectable for tests).
    """

    def __init__(self, path: str | Path, config: RecordConfig | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.config = config = config or RecordConfig()
        self.base = Path(path)
        self.bag: Path | None = self.base if is_bag(self.base) else None
        self._split = config.split_size > 0 or config.split_duration > 0
        self._clock = clock
        self._channels: list[ChannelSpec] = []
        self._ids: dict[str, int] = {}
        self._sequence: dict[str, int] = {}
        self.files: list[Path] = []
        self.messages = 0
        self.bytes_closed = 0               #: bytes of the files already finished
        self.error: RecordingError | None = None
        self._writer: Writer | None = None
        self._stream: _UnbufferedFile | None = None
        self._file_stats: list[FileStats] = []
        self._topic_counts: dict[str, int] = {}
        self._schema_ids: dict[str, int] = {}
        if self.bag is not None:
            if self.bag.exists():
                raise RecordingError(f'cannot create the bag {self.bag}: it exists (never '
                                     'overwritten)')
        elif self._split:
            taken = sorted(self.base.parent.glob(f'{self.base.stem}_*{self.base.suffix}'))
            if self.base.exists() or taken:
                raise RecordingError(f'cannot create the split recording {self.base}: '
                                     f'{(taken or [self.base])[0]} exists (never overwritten)')
        self._open_next()

    # -- files ---------------------------------------------------------------------------
    def _guard(self, what: str, action: Callable[[], object],
               where: Path | None = None) -> object:
        if self.error is not None:
            raise self.error
        try:
            return action()
        except OSError as exc:
            where = where or (self.files[-1] if self.files else self.base)
            kept = f'{self.messages} messages written before stay readable up to the last ' \
                   'complete chunk' if self.messages else 'nothing was recorded'
            self.error = RecordingError(f'cannot {what} {where}: {exc.strerror or exc}; '
                                        f'{kept}')
            self._abandon()
            raise self.error from exc

    def _open_next(self) -> None:
        path = split_paths(self.base, len(self.files), self._split)

        def start() -> None:               # (a bag's directory is new: never shared)
            path.parent.mkdir(parents=True, exist_ok=self.bag is None or bool(self.files))
            self._stream = _UnbufferedFile(path)
            self.files.append(path)
            self._file_stats.append(FileStats(path.name))
            self._writer = Writer(self._stream, chunk_size=int(self.config.chunk_size),
                                  compression=COMPRESSION[self.config.compression])
            self._writer.start(profile='ros2', library=LIBRARY)
            self._ids = {}
            self._schema_ids = {}
            for spec in self._channels:
                self._register(spec)

        self._guard('create', start)
        self._write_metadata()
        now = self._clock()
        self._chunk_opened = self._synced = now
        self._file_first_log_ns: int | None = None

    def _register(self, spec: ChannelSpec) -> None:
        """The channel in the current file, with its type's schema (once per type)."""
        schema_id = self._schema_ids.get(spec.type_name)
        if schema_id is None:
            schema_id = self._schema_ids[spec.type_name] = self._writer.register_schema(
                spec.type_name, 'ros2msg', spec.schema.encode())
        self._ids[spec.topic] = self._writer.register_channel(
            spec.topic, 'cdr', schema_id, dict(spec.metadata))

    def _abandon(self) -> None:
        """After a write error: close the file without writing more (nothing would fit)."""
        if self._stream is not None:
            try:
                self._stream.close()
            except OSError:
                pass
        self._stream = self._writer = None

    # -- writing -------------------------------------------------------------------------
    def add_channel(self, spec: ChannelSpec) -> None:
        """Register a topic (once; before or between its messages)."""
        if spec.topic in self._sequence:
            return
        self._channels.append(spec)
        self._sequence[spec.topic] = 0
        self._topic_counts[spec.topic] = 0
        self._guard('write to', lambda: self._register(spec))

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int) -> None:
        """One serialized (CDR) message of a registered topic."""
        if self.error is not None:
            raise self.error
        if self._split and self._file_first_log_ns is not None and self._due_for_split(
                log_time_ns):
            self._rotate()
        self._sequence[topic] += 1
        self._guard('write to', lambda: self._writer.add_message(
            self._ids[topic], log_time=log_time_ns, data=data, publish_time=publish_time_ns,
            sequence=self._sequence[topic]))
        if self._file_first_log_ns is None:
            self._file_first_log_ns = log_time_ns
        self.messages += 1
        self._topic_counts[topic] += 1
        self._file_stats[-1].add(log_time_ns)
        self.tick()

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """A metadata record (key-value strings) in the current file."""
        self._guard('write to', lambda: self._writer.add_metadata(name, dict(data)))

    def tick(self) -> None:
        """Close a chunk that is chunk_interval old, fsync when due (call it now and then)."""
        if self._writer is None:
            return
        now = self._clock()
        if now - self._chunk_opened >= self.config.chunk_interval:
            self._guard('write to', self._writer.flush)
            self._chunk_opened = now
        if self.config.fsync_interval and now - self._synced >= self.config.fsync_interval:
            self._guard('sync', self._stream.fsync)
            self._synced = now

    def _due_for_split(self, log_time_ns: int) -> bool:
        cfg = self.config
        return bool((cfg.split_size and self._stream.size >= cfg.split_size) or
                    (cfg.split_duration and
                     (log_time_ns - self._file_first_log_ns) * 1e-9 >= cfg.split_duration))

    def _rotate(self) -> None:
        self._finish_file()
        self._open_next()

    def _write_metadata(self) -> None:
        """metadata.yaml of a bag as it stands (the open file with its counts so far)."""
        if self.bag is None:
            return
        topics = [TopicEntry(spec.topic, spec.type_name,
                             spec.metadata.get('offered_qos_profiles', ''),
                             spec.metadata.get('topic_type_hash', ''),
                             self._topic_counts[spec.topic]) for spec in self._channels]
        text = metadata_text(self._file_stats, topics)
        self._guard('write', lambda: write_metadata(self.bag, text), self.bag / METADATA)

    def _finish_file(self) -> None:
        def finish() -> None:
            self._writer.finish()
            self._stream.fsync()
            self._stream.close()

        self._guard('finish', finish)
        self.bytes_closed += self._stream.size
        self._stream = self._writer = None

    @property
    def bytes_written(self) -> int:
        """Bytes handed to the OS so far, over every file."""
        return self.bytes_closed + (self._stream.size if self._stream is not None else 0)

    @property
    def target(self) -> Path:
        """What the recording is: the bag directory, or the bare file (the first, split)."""
        return self.bag if self.bag is not None else self.files[0] if self.files else \
            self.base

    def close(self) -> list[Path]:
        """Finish the file (summary, footer) and, for a bag, write its final metadata.yaml;
        the files written. Idempotent; after an error the file (and metadata.yaml) is left
        as written (readable up to its last complete chunk)."""
        if self._writer is not None and self.error is None:
            self._finish_file()
            self._write_metadata()
        return list(self.files)
