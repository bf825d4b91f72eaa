"""rosbag2 bag directories: `metadata.yaml` written and read, the bag's files found (pure).

A bag is what `ros2 bag record -s mcap -o NAME` makes: a directory NAME holding
NAME_0.mcap, NAME_1.mcap, ... (one per split) and `metadata.yaml`, the
`rosbag2_bagfile_information` of rosbag2's metadata version 9: storage_identifier `mcap`,
relative_file_paths, per-file `files` (path, starting_time, duration, message_count), the
bag's starting_time, duration and message_count, and `topics_with_message_count` (name,
type, serialization_format `cdr`, offered_qos_profiles as a YAML string with the policy
names of version 9, type_description_hash). compression_format and compression_mode are
empty: the chunk compression is inside the MCAP files (what rosbag2's MCAP plugin does
with its own compression).
"""

from __future__ import annotations

import dataclasses
import os
import re
from pathlib import Path

import yaml

from valve_twin.errors import RecordingError

METADATA = 'metadata.yaml'
VERSION = 9               #: rosbag2's metadata version (Jazzy on; `rosbags` writes it too)
STORAGE = 'mcap'

# The rmw enum values (what version 8 and the MCAP channel metadata carry) -> the names
# version 9 writes.
_POLICY_NAMES = {
    'history': ('system_default', 'keep_last', 'keep_all', 'unknown'),
    'reliability': ('system_default', 'reliable', 'best_effort', 'unknown', 'best_available'),
    'durability': ('system_default', 'transient_local', 'volatile', 'unknown',
                   'best_available'),
    'liveliness': ('system_default', 'automatic', 'manual_by_node', 'manual_by_topic',
                   'unknown', 'best_available'),
}
_PART = re.compile(r'(.*)_(\d+)\.mcap')


@dataclasses.dataclass
class FileStats:
    """One file of a bag as metadata.yaml lists it: its name in the bag, message count
    and first and last log time [ns since the epoch] (None: no message yet)."""

    name: str
    messages: int = 0
    first_ns: int | None = None
    last_ns: int | None = None

    def add(self, log_time_ns: int) -> None:
        self.messages += 1
        self.first_ns = log_time_ns if self.first_ns is None else min(self.first_ns,
                                                                       log_time_ns)
        self.last_ns = log_time_ns if self.last_ns is None else max(self.last_ns, log_time_ns)


@dataclasses.dataclass(frozen=True)
class TopicEntry:
    """One topic of a bag: name, type, the channel's offered_qos_profiles (either version's
    form), type hash ('' if unknown), messages recorded."""

    name: str
    type_name: str
    offered_qos_profiles: str
    type_hash: str
    messages: int


def qos_v9(text: str) -> str:
    """offered_qos_profiles in version 9's form (policy names) from version 8's (the rmw
    integers) or 9's; '' stays ''; what does not parse is kept as it is."""
    if not text.strip():
        return ''
    try:
        profiles = yaml.safe_load(text)
    except yaml.YAMLError:
        return text
    if not isinstance(profiles, list):
        return text
    out = []
    for profile in profiles:
        if not isinstance(profile, dict):
            return text
        entry = dict(profile)
        for policy, names in _POLICY_NAMES.items():
            value = entry.get(policy)
            if isinstance(value, int) and not isinstance(value, bool) and \
                    0 <= value < len(names):
                entry[policy] = names[value]
        out.append(entry)
    return yaml.safe_dump(out, sort_keys=False).strip()


def _span(first: int | None, last: int | None) -> tuple[int, int]:
    return (first or 0, (last - first) if first is not None and last is not None else 0)


def metadata_text(files: list[FileStats], topics: list[TopicEntry]) -> str:
    """metadata.yaml of a bag of these files (in order) and topics."""
    firsts = [f.first_ns for f in files if f.first_ns is not None]
    lasts = [f.last_ns for f in files if f.last_ns is not None]
    start, duration = _span(min(firsts, default=None), max(lasts, default=None))
    info = {
        'version': VERSION,
        'storage_identifier': STORAGE,
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': sum(f.messages for f in files),
        'topics_with_message_count': [
            {'topic_metadata': {'name': t.name, 'type': t.type_name,
                                'serialization_format': 'cdr',
                                'offered_qos_profiles': qos_v9(t.offered_qos_profiles),
                                'type_description_hash': t.type_hash},
             'message_count': t.messages} for t in topics],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [f.name for f in files],
        'files': [{'path': f.name,
                   'starting_time': {'nanoseconds_since_epoch': _span(f.first_ns,
                                                                      f.last_ns)[0]},
                   'duration': {'nanoseconds': _span(f.first_ns, f.last_ns)[1]},
                   'message_count': f.messages} for f in files],
        'custom_data': None,
        'ros_distro': os.environ.get('ROS_DISTRO', ''),
    }
    return yaml.safe_dump({'rosbag2_bagfile_information': info}, sort_keys=False,
                          default_flow_style=False)


def write_metadata(bag: Path, text: str) -> None:
    """Replace bag/metadata.yaml atomically (a crash leaves the old or the new one)."""
    target = bag / METADATA
    tmp = bag / (METADATA + '.tmp')
    with open(tmp, 'w', encoding='utf-8') as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, target)


def read_metadata(bag: Path) -> dict:
    """The rosbag2_bagfile_information of bag/metadata.yaml; RecordingError if it is not
    rosbag2 metadata."""
    path = bag / METADATA
    try:
        data = yaml.safe_load(path.read_text(encoding='utf-8'))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise RecordingError(f'cannot read {path}: {exc}') from None
    info = data.get('rosbag2_bagfile_information') if isinstance(data, dict) else None
    if not isinstance(info, dict):
        raise RecordingError(f'{path} is not rosbag2 metadata (no rosbag2_bagfile_information)')
    return info


def part_index(path: Path) -> tuple[str, int] | None:
    """('NAME', i) for a file NAME_i.mcap, else None."""
    m = _PART.fullmatch(path.name)
    return (m.group(1), int(m.group(2))) if m else None


def _sorted_parts(paths: list[Path]) -> list[Path]:
    """MCAP files in split order: by NAME, then the index i of NAME_i.mcap."""
    def key(p: Path):
        part = part_index(p)
        return (part[0], part[1], p.name) if part else (p.stem, -1, p.name)
    return sorted(paths, key=key)


@dataclasses.dataclass
class BagFiles:
    """A bag directory's files in order, its metadata (None if missing or unreadable) and
    what did not fit (a listed file missing, metadata unreadable, files it does not list)."""

    files: list[Path]
    metadata: dict | None
    problems: list[str]


def bag_files(bag: Path) -> BagFiles:
    """The files of bag in split order: those metadata.yaml lists (relative_file_paths,
    in order), then any other .mcap in the directory (a recorder killed right after it
    opened a split); without metadata, every .mcap by NAME_i.mcap order."""
    problems: list[str] = []
    metadata = None
    present = [p for p in bag.iterdir() if p.suffix == '.mcap' and p.is_file()]
    listed: list[Path] = []
    if (bag / METADATA).exists():
        try:
            metadata = read_metadata(bag)
            names = metadata.get('relative_file_paths') or []
            if not isinstance(names, list):
                raise RecordingError(f'{bag / METADATA}: relative_file_paths is not a list')
        except RecordingError as exc:
            metadata, names = None, []
            problems.append(f'{exc}; reading the .mcap files in the directory')
        for name in names:
            path = bag / str(name)
            if not path.exists():
                path = bag / Path(str(name)).name      # rosbag2 before 5: 'NAME/NAME_0.db3'
            if path.exists():
                if path not in listed:
                    listed.append(path)
            else:
                problems.append(f'{METADATA} lists {name}, which is missing')
    else:
        problems.append(f'no {METADATA} (the bag is read from its .mcap files)')
    extra = _sorted_parts([p for p in present if p not in listed])
    if metadata is not None and extra:
        problems.append(f'{METADATA} does not list {", ".join(p.name for p in extra)} '
                        '(read after the listed files)')
    return BagFiles(listed + extra, metadata, problems)
