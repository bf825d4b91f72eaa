"""Read MCAP recordings record by record, recovering what a crash or a bad disk left (pure).

A recording is a rosbag2 bag directory (its files in the order metadata.yaml lists them,
or by their NAME_<i>.mcap index without it; its metadata.yaml names it too), a bare
`.mcap` file, the first file of a split (NAME_0.mcap: the whole bag, or the series of
loose NAME_<i>.mcap beside it), or the base name PATH.mcap of a loose split series
PATH_0.mcap, PATH_1.mcap, ... that does not exist itself.

The reader walks the file's records in order instead of trusting its summary, so a file
without a footer (a killed recorder, a full disk) yields every message of its complete
chunks, and a chunk that fails its CRC or does not decompress (a flipped bit) is skipped
and reported while the chunks after it are still read. `ScanReport.integrity` says which:
`complete` (footer reached, every record sound), `truncated` (the file ends early), or
`corrupt` (records were skipped, or the file could not be followed past a damaged record
header).
"""

from __future__ import annotations

import dataclasses
import io
import re
from pathlib import Path
from typing import Iterable, Iterator

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Footer, Header, Message, Schema
from mcap.stream_reader import breakup_chunk

from valve_twin.errors import RecordingError
from valve_twin.io.bag_metadata import bag_files, METADATA, part_index

MAGIC = b'\x89MCAP0\r\n'
_KNOWN = {int(op) for op in Opcode}
_PRIVATE = 0x80           # opcodes from here on are application records: skipped (spec)


@dataclasses.dataclass(frozen=True)
class RecordedMessage:
    """One message as recorded: times in ns since the epoch, data serialized (CDR)."""

    topic: str
    type_name: str
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    data: bytes


@dataclasses.dataclass
class ScanReport:
    """What reading one file found."""

    path: Path
    size: int = 0
    profile: str = ''
    integrity: str = 'complete'         #: complete | truncated | corrupt
    problems: list[str] = dataclasses.field(default_factory=list)
    messages: int = 0                   #: messages read (recovered, when not complete)
    chunks: int = 0
    bad_records: int = 0
    readable_bytes: int = 0             #: end of the last sound record


@dataclasses.dataclass
class RecordingLayout:
    """Where a recording's messages are: its files in order; for a bag, its directory,
    metadata (None without a readable metadata.yaml) and what did not fit."""

    files: list[Path]
    bag: Path | None = None
    metadata: dict | None = None
    problems: list[str] = dataclasses.field(default_factory=list)


def _loose_series(folder: Path, name: str) -> list[Path]:
    """folder's NAME_0.mcap, NAME_1.mcap, ..., in index order."""
    pattern = re.compile(re.escape(name) + r'_(\d+)\.mcap')
    parts = sorted(((int(m.group(1)), p) for p in folder.iterdir()
                    if (m := pattern.fullmatch(p.name))), key=lambda item: item[0])
    return [p for _, p in parts]


def recording_layout(path: str | Path) -> RecordingLayout:
    """The files of the recording at path, in order (see the module docstring)."""
    path = Path(path)
    if path.name == METADATA and path.is_file():       # a bag named by its metadata.yaml
        path = path.parent
    if path.is_dir():
        found = bag_files(path)
        if not found.files:
            raise RecordingError(f'no recording at {path} (a directory without .mcap files)')
        return RecordingLayout(found.files, path, found.metadata, found.problems)
    if path.exists():
        part = part_index(path)
        if part is None or part[1] != 0:
            return RecordingLayout([path])
        if (path.parent / METADATA).exists():          # the first file of a bag
            found = bag_files(path.parent)
            if found.files and found.files[0] == path:
                return RecordingLayout(found.files, path.parent, found.metadata,
                                       found.problems)
            return RecordingLayout([path])
        return RecordingLayout(_loose_series(path.parent, part[0]))
    if path.suffix == '.mcap' and path.parent.is_dir():
        series = _loose_series(path.parent, path.stem)
        if series:
            return RecordingLayout(series)
    raise RecordingError(f'no recording at {path}')


def recording_files(path: str | Path) -> list[Path]:
    """The files of the recording at path, in order (see recording_layout)."""
    return recording_layout(path).files


class RecordingReader:
    """Iterate the messages of a recording (a bag, one file or a split series), in file
    order.

    After (or during) iteration, `reports` holds one ScanReport per file read, `schemas`
    the schema records by type name and `channels` the channel records by topic. `layout`
    says where the files came from (a bag's directory and metadata).
    """

    def __init__(self, path: str | Path) -> None:
        self.layout = recording_layout(path)
        self.files = self.layout.files
        self.reports: list[ScanReport] = []
        self.schemas: dict[str, Schema] = {}
        self.channels: dict[str, Channel] = {}

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[RecordedMessage]:
        """Every readable message (of topics, if given); problems go to the reports."""
        wanted = set(topics) if topics is not None else None
        self.reports = []
        for path in self.files:
            report = ScanReport(path)
            self.reports.append(report)
            yield from _FileScan(path, report, self, wanted).messages()

    @property
    def problems(self) -> list[str]:
        """What the layout (a bag's metadata) and the files read so far did not fit."""
        return self.layout.problems + [f'{r.path.name}: {p}' for r in self.reports
                                       for p in r.problems]

    @property
    def integrity(self) -> str:
        """The worst of the files' (complete < truncated < corrupt)."""
        order = ['complete', 'truncated', 'corrupt']
        return max((r.integrity for r in self.reports), key=order.index, default='complete')


class _FileScan:
    def __init__(self, path: Path, report: ScanReport, owner: RecordingReader,
                 wanted: set[str] | None) -> None:
        self.path, self.report, self.owner, self.wanted = path, report, owner, wanted
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.seen = 0                       #: messages read, of every topic

    def messages(self) -> Iterator[RecordedMessage]:
        report = self.report
        try:
            f = open(self.path, 'rb')
        except OSError as exc:
            raise RecordingError(f'cannot read {self.path}: {exc.strerror or exc}') from exc
        with f:
            report.size = self.path.stat().st_size
            if f.read(len(MAGIC)) != MAGIC:
                raise RecordingError(f'{self.path} is not an MCAP file (bad magic bytes)')
            expected = self._summary(f)
            f.seek(len(MAGIC))
            offset = report.readable_bytes = len(MAGIC)
            while True:
                head = f.read(9)
                if not head:
                    self._problem('truncated', f'ends at byte {offset} without a footer (the '
                                  'recorder did not finish: killed, or the disk filled up)')
                    return
                opcode, length = head[0], int.from_bytes(head[1:9], 'little')
                if len(head) < 9 or length > report.size - offset - 9:
                    self._problem('truncated', f'ends inside a record at byte {offset} of '
                                  f'{report.size}: the data after byte {offset} is lost')
                    return
                if opcode not in _KNOWN and opcode < _PRIVATE:
                    self._problem('corrupt', f'unreadable record header at byte {offset} '
                                  f'(opcode 0x{opcode:02x}); the rest of the file is skipped')
                    return
                body = f.read(length)
                try:
                    yield from self._record(opcode, body)
                except Exception as exc:       # a damaged record: skip it, keep reading
                    report.bad_records += 1
                    self._problem('corrupt', f'{Opcode(opcode).name.lower()} record at byte '
                                  f'{offset} skipped: {type(exc).__name__}: {exc}')
                else:
                    report.readable_bytes = offset + 9 + length
                offset += 9 + length
                if opcode == Opcode.FOOTER:
                    if f.read(len(MAGIC)) != MAGIC:
                        self._problem('truncated', 'the closing magic bytes are missing')
                    if expected is not None and expected != self.seen:
                        self._problem('corrupt', f'{expected - self.seen} of the {expected} '
                                      'messages the summary counts were not found')
                    return

    def _summary(self, f) -> int | None:
        """If the file has an intact summary: learn its schemas and channels first (the
        writer puts them inside the chunk current at registration; that chunk may be the
        damaged one) and return the message count it states."""
        try:
            f.seek(0)
            summary = make_reader(f).get_summary()
        except Exception:                  # no footer or a damaged summary: walk only
            return None
        if summary is None:
            return None
        for schema in summary.schemas.values():
            self.schemas[schema.id] = schema
            self.owner.schemas[schema.name] = schema
        for channel in summary.channels.values():
            self.channels[channel.id] = channel
            self.owner.channels[channel.topic] = channel
        stats = summary.statistics
        return stats.message_count if stats is not None else None

    def _problem(self, kind: str, text: str) -> None:
        if self.report.integrity != 'corrupt':
            self.report.integrity = kind
        self.report.problems.append(text)

    def _record(self, opcode: int, body: bytes) -> Iterator[RecordedMessage]:
        stream = ReadDataStream(io.BytesIO(body))
        if opcode == Opcode.CHUNK:
            records = breakup_chunk(Chunk.read(stream), validate_crc=True)
            self.report.chunks += 1
        elif opcode == Opcode.MESSAGE:
            records = [Message.read(stream, len(body))]
        elif opcode == Opcode.SCHEMA:
            records = [Schema.read(stream)]
        elif opcode == Opcode.CHANNEL:
            records = [Channel.read(stream)]
        elif opcode == Opcode.HEADER:
            self.report.profile = Header.read(stream).profile
            return
        elif opcode == Opcode.FOOTER:
            Footer.read(stream)
            return
        else:
            return
        for record in records:
            yield from self._inner(record)

    def _inner(self, record) -> Iterator[RecordedMessage]:
        if isinstance(record, Schema):
            self.schemas[record.id] = record
            self.owner.schemas[record.name] = record
        elif isinstance(record, Channel):
            self.channels[record.id] = record
            self.owner.channels[record.topic] = record
        elif isinstance(record, Message):
            channel = self.channels.get(record.channel_id)
            if channel is None:
                raise ValueError(f'message on unknown channel {record.channel_id}')
            self.seen += 1
            if self.wanted is not None and channel.topic not in self.wanted:
                return
            schema = self.schemas.get(channel.schema_id)
            self.report.messages += 1
            yield RecordedMessage(channel.topic, schema.name if schema else '',
                                  record.log_time, record.publish_time, record.sequence,
                                  record.data)
