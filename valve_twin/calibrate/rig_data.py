"""A bench recording of the valve as SI arrays: `RigData` and `read_rig` (pure: no rclpy).

A rig recording is either
- a table (`.csv` or `.parquet`) with columns t [s], q [m³/s], p [Pa] and optionally
  x [m], one row per sample on one clock; a CSV may open with `# key = value` comment
  lines (kept as metadata), a Parquet file's schema metadata is kept too; or
- a ROS 2 recording (a bag directory or an `.mcap` file, read with
  `valve_twin.io.mcap_reader.RecordingReader`, so a truncated or damaged file yields what
  it holds and the damage is noted) with the flow on /dyno/flow_rate (std_msgs/Float64,
  m³/s, at its log time), the upstream pressure on /rig/pressure
  (sensor_msgs/FluidPressure, Pa, at its header stamp) and optionally the lift on
  /rig/lift (sensor_msgs/JointState, position[0] in m, at its header stamp).

A mapping file (YAML) names other columns, topics, fields, time sources and units, one
entry per quantity (`t`, `q`, `p`, `x`), e.g.::

    t: {column: time_ms, unit: ms}
    q: {topic: /bench/flow, field: data, stamp: log, unit: L/min}
    p: {topic: /bench/p_up, field: fluid_pressure, stamp: header, unit: bar}
    x: {topic: /bench/joints, field: position[1], stamp: header, unit: mm}
    # x: null   -> ignore the lift even if it is there

In a recording each signal keeps its own sample times; `RigData` puts them on the
pressure's: the pressure samples inside the time span every signal covers, the flow and
the lift linearly interpolated there. `RigData.series` keeps each signal as recorded
(SI, on the same time origin). Bad input raises ParameterError with a one-line message
naming the value and its unit.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from valve_twin.contract import FLOW_RATE, RIG_LIFT, RIG_PRESSURE
from valve_twin.errors import ParameterError, RecordingError

LPM = 1.0 / 60000.0             #: 1 L/min in m³/s

UNITS: dict[str, dict[str, float]] = {
    't': {'s': 1.0, 'ms': 1e-3, 'us': 1e-6, 'µs': 1e-6, 'ns': 1e-9},
    'q': {'m^3/s': 1.0, 'm³/s': 1.0, 'm3/s': 1.0, 'L/min': LPM, 'l/min': LPM, 'lpm': LPM,
          'L/s': 1e-3, 'l/s': 1e-3, 'cm^3/s': 1e-6, 'cm³/s': 1e-6},
    'p': {'Pa': 1.0, 'kPa': 1e3, 'MPa': 1e6, 'bar': 1e5, 'mbar': 100.0, 'psi': 6894.757293168},
    'x': {'m': 1.0, 'mm': 1e-3, 'um': 1e-6, 'µm': 1e-6},
}
"""Units each quantity may be given in, with their factor to SI (s, m³/s, Pa, m)."""
SI_UNIT = {'t': 's', 'q': 'm^3/s', 'p': 'Pa', 'x': 'm'}
NAMES = {'t': 'time', 'q': 'flow', 'p': 'pressure', 'x': 'lift'}
OPTIONAL = ('x',)

PLAUSIBLE = {'q': 1.0, 'p': 1e9, 'x': 0.1}
"""Largest magnitude [SI] a damper valve's flow [m³/s], pressure [Pa] and lift [m] can
reach: beyond it the unit is wrong (L/min read as m³/s, mm read as m); a pressure in bar
read as Pa passes and needs a mapping file."""
RATE_HZ_RANGE = (100.0, 1e7)
"""Sample rates [Hz] a rig's pressure may have; outside, the time unit is wrong."""

FLOW_TOPIC = FLOW_RATE                 # the dyno's measured flow: the graph's flow topic
PRESSURE_TOPIC = RIG_PRESSURE           # the contract's names (valve_twin.contract)
LIFT_TOPIC = RIG_LIFT
FLOW_TYPE = 'std_msgs/msg/Float64'
PRESSURE_TYPE = 'sensor_msgs/msg/FluidPressure'
LIFT_TYPE = 'sensor_msgs/msg/JointState'
STAMPS = ('header', 'log', 'publish')
TABLE_SUFFIXES = ('.csv', '.parquet')


@dataclasses.dataclass(frozen=True)
class Source:
    """Where one quantity comes from: a table column, or a topic's field and time."""

    quantity: str                 #: t, q, p or x
    unit: str                     #: one of UNITS[quantity]
    column: str | None = None     #: table column
    topic: str | None = None      #: recording topic
    field: str | None = None      #: message field path, e.g. 'data', 'position[0]'
    stamp: str = 'header'         #: header (header.stamp), log or publish time

    @property
    def factor(self) -> float:
        """Factor from the given unit to SI."""
        return UNITS[self.quantity][self.unit]


DEFAULT_SOURCES: dict[str, Source] = {
    't': Source('t', 's', column='t'),
    'q': Source('q', 'm^3/s', column='q', topic=FLOW_TOPIC, field='data', stamp='log'),
    'p': Source('p', 'Pa', column='p', topic=PRESSURE_TOPIC, field='fluid_pressure'),
    'x': Source('x', 'm', column='x', topic=LIFT_TOPIC, field='position[0]'),
}
"""The contract's names: columns t, q, p, x; topics and fields of the ROS 2 recording."""


def load_mapping(mapping: str | Path | Mapping[str, Any] | None) -> dict[str, Source | None]:
    """The sources of t, q, p, x: the contract's, overridden by a mapping (a YAML file's
    path or its dict); an entry `null` drops an optional quantity (x)."""
    sources: dict[str, Source | None] = dict(DEFAULT_SOURCES)
    if mapping is None:
        return sources
    where = 'mapping'
    if isinstance(mapping, (str, Path)):
        import yaml
        where = f'mapping file {mapping}'
        try:
            mapping = yaml.safe_load(Path(mapping).read_text())
        except OSError as exc:
            raise ParameterError(f'{where} cannot be read: {exc.strerror or exc}') from None
        except yaml.YAMLError as exc:
            raise ParameterError(f'{where} is not YAML: {str(exc).splitlines()[0]}') from None
        mapping = mapping or {}
    if not isinstance(mapping, Mapping):
        raise ParameterError(f'{where} must map t, q, p, x to their sources, got {mapping!r}')
    for key, entry in mapping.items():
        if key not in DEFAULT_SOURCES:
            raise ParameterError(f'{where}: unknown quantity {key!r}; known: t, q, p, x')
        if entry is None:
            if key not in OPTIONAL:
                raise ParameterError(f'{where}: {key} ({NAMES[key]}) cannot be dropped')
            sources[key] = None
            continue
        if not isinstance(entry, Mapping):
            raise ParameterError(f'{where}: {key} must be a mapping of column/topic/field/'
                                 f'stamp/unit, got {entry!r}')
        unknown = sorted(set(entry) - {'column', 'topic', 'field', 'stamp', 'unit'})
        if unknown:
            raise ParameterError(f'{where}: {key}: unknown key(s) {", ".join(unknown)}; '
                                 'known: column, topic, field, stamp, unit')
        base = DEFAULT_SOURCES[key]
        values = {name: entry.get(name, getattr(base, name))
                  for name in ('unit', 'column', 'topic', 'field', 'stamp')}
        for name, value in values.items():
            if value is not None and not isinstance(value, str):
                raise ParameterError(f'{where}: {key}.{name} = {value!r} must be a string')
        if values['unit'] not in UNITS[key]:
            raise ParameterError(f'{where}: {key}.unit = {values["unit"]!r} is not a '
                                 f'{NAMES[key]} unit; known: {", ".join(UNITS[key])}')
        if values['stamp'] not in STAMPS:
            raise ParameterError(f'{where}: {key}.stamp = {values["stamp"]!r} must be one '
                                 f'of {", ".join(STAMPS)}')
        if values['field'] is not None:
            _field_path(values['field'], f'{where}: {key}.field')
        sources[key] = Source(key, **values)
    return sources


@dataclasses.dataclass(frozen=True)
class RigData:
    """A rig recording on one time base, SI units.

    t [s] (strictly increasing, from the recording's origin), q [m³/s] (positive into the
    valve), p [Pa] (upstream gauge pressure), x [m] (lift) or None. `rates` holds each
    signal's sample rate as recorded [Hz] (the inverse of its median interval); `series`
    each signal as recorded, {name: (t [s], values [SI])}; `source` says what was read,
    `notes` what did not fit (a truncated recording, dropped samples), `meta` the
    recording's metadata (strings), `t_origin_ns` the origin of t in ns since the epoch
    (recordings) or None (tables: t as given).
    """

    t: np.ndarray
    q: np.ndarray
    p: np.ndarray
    x: np.ndarray | None = None
    rates: dict[str, float] = dataclasses.field(default_factory=dict)
    source: str = ''
    notes: tuple[str, ...] = ()
    meta: dict[str, str] = dataclasses.field(default_factory=dict)
    series: dict[str, tuple[np.ndarray, np.ndarray]] = dataclasses.field(default_factory=dict)
    t_origin_ns: int | None = None

    def __post_init__(self) -> None:
        where = self.source or 'rig data'
        t = _checked(np.asarray(self.t, dtype=np.float64), 't', where)
        _increasing(t, 't', where)
        object.__setattr__(self, 't', t)
        for name in ('q', 'p', 'x'):
            value = getattr(self, name)
            if value is None:
                if name in OPTIONAL:
                    continue
                raise ParameterError(f'{where}: {name} ({NAMES[name]}) is missing')
            value = _checked(np.asarray(value, dtype=np.float64), name, where)
            if value.shape != t.shape:
                raise ParameterError(f'{where}: {name} has {value.size} samples, t has '
                                     f'{t.size}')
            _plausible(value, name, where)
            object.__setattr__(self, name, value)
        if not self.rates:
            object.__setattr__(self, 'rates', {n: rate_hz(t) for n in ('q', 'p', 'x')
                                               if getattr(self, n) is not None})
        if not self.series:
            object.__setattr__(self, 'series', {n: (t, getattr(self, n)) for n in
                                                ('q', 'p', 'x') if getattr(self, n) is not None})

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.t.size)

    @property
    def duration(self) -> float:
        """t[-1] - t[0] [s]."""
        return float(self.t[-1] - self.t[0])

    @property
    def rate_hz(self) -> float:
        """Sample rate of the common time base (the pressure's) [Hz]."""
        return rate_hz(self.t)


def rate_hz(t: np.ndarray) -> float:
    """Sample rate [Hz] of times t [s]: the inverse of the median interval."""
    if t.size < 2:
        return math.nan
    return float(1.0 / np.median(np.diff(t)))


def _checked(values: np.ndarray, name: str, where: str) -> np.ndarray:
    if values.ndim != 1:
        raise ParameterError(f'{where}: {name} must be one value per sample, got shape '
                             f'{values.shape}')
    if values.size < 2:
        raise ParameterError(f'{where}: {name} ({NAMES[name]}) holds {values.size} '
                             'sample(s); at least 2 are needed')
    bad = ~np.isfinite(values)
    if bad.any():
        i = int(np.argmax(bad))
        raise ParameterError(f'{where}: {name} ({NAMES[name]}) has {int(bad.sum())} NaN or '
                             f'infinite value(s), the first at sample {i}: {values[i]} '
                             f'{SI_UNIT[name]}')
    return values


def _increasing(t: np.ndarray, name: str, where: str) -> None:
    steps = np.diff(t)
    if (steps <= 0).any():
        i = int(np.argmax(steps <= 0)) + 1
        raise ParameterError(f'{where}: {name} is not strictly increasing at sample {i}: '
                             f'{t[i]:.9g} s after {t[i - 1]:.9g} s')


def _plausible(values: np.ndarray, name: str, where: str) -> None:
    peak = float(np.max(np.abs(values)))
    if peak > PLAUSIBLE[name]:
        raise ParameterError(
            f'{where}: {name} ({NAMES[name]}) reaches {peak:g} {SI_UNIT[name]}, more than a '
            f'damper valve can ({PLAUSIBLE[name]:g} {SI_UNIT[name]}): wrong unit? name the '
            'unit in a mapping file')


def _check_rate(t: np.ndarray, where: str) -> None:
    rate = rate_hz(t)
    lo, hi = RATE_HZ_RANGE
    if not lo <= rate <= hi:
        raise ParameterError(f'{where}: the pressure is sampled at {rate:g} Hz (from t in '
                             f's), outside {lo:g}-{hi:g} Hz: wrong time unit? name it in '
                             'a mapping file')


def align(series: Mapping[str, tuple[np.ndarray, np.ndarray]], where: str = 'rig data'
          ) -> tuple[np.ndarray, dict[str, np.ndarray], list[str]]:
    """The signals {name: (t [s], values)} on the pressure's times inside the span all of
    them cover (the others linearly interpolated); returns (t, {name: values}, notes)."""
    t_p, _ = series['p']
    start = max(float(s[0][0]) for s in series.values())
    end = min(float(s[0][-1]) for s in series.values())
    keep = (t_p >= start - 1e-12) & (t_p <= end + 1e-12)
    notes = []
    if not keep.any():
        spans = ', '.join(f'{n} {s[0][0]:.6g}-{s[0][-1]:.6g} s' for n, s in series.items())
        raise ParameterError(f'{where}: the signals do not overlap in time ({spans})')
    if not keep.all():
        notes.append(f'{int((~keep).sum())} pressure samples outside the span of the other '
                     f'signals ({start:.6g}-{end:.6g} s) dropped')
    t = t_p[keep]
    out = {}
    for name, (ts, vs) in series.items():
        out[name] = vs[keep] if name == 'p' else np.interp(t, ts, vs)
    return t, out, notes


def read_rig(path: str | Path, mapping: str | Path | Mapping[str, Any] | None = None
             ) -> RigData:
    """Read a rig recording (see the module): a .csv/.parquet table, a bag directory or
    an .mcap file; `mapping` is a mapping file (YAML) or its dict."""
    path = Path(path)
    sources = load_mapping(mapping)
    if path.suffix.lower() in TABLE_SUFFIXES:
        return _read_table(path, sources)
    if path.is_dir() or path.suffix.lower() == '.mcap' or path.name == 'metadata.yaml':
        return _read_recording(path, sources)
    if not path.exists():
        raise ParameterError(f'rig recording {path} does not exist')
    raise ParameterError(f'rig recording {path}: unknown kind {path.suffix!r}; expected a '
                         '.csv or .parquet table, a bag directory or an .mcap file')


# -- tables ---------------------------------------------------------------------------------

def _csv_comments(path: Path) -> tuple[int, dict[str, str]]:
    """Leading '#' lines: their number and their `key = value` pairs."""
    meta, skip = {}, 0
    with open(path, encoding='utf-8', errors='replace') as f:
        for line in f:
            if not line.startswith('#'):
                break
            skip += 1
            key, sep, value = line[1:].partition('=')
            if sep:
                meta[key.strip()] = value.strip()
    return skip, meta


def _read_table(path: Path, sources: dict[str, Source | None]) -> RigData:
    import pyarrow as pa
    where = str(path)
    if not path.is_file():
        raise ParameterError(f'rig table {path} does not exist')
    if path.stat().st_size == 0:
        raise ParameterError(f'rig table {path} is empty (0 bytes)')
    meta: dict[str, str] = {}
    try:
        if path.suffix.lower() == '.csv':
            import pyarrow.csv as pacsv
            skip, meta = _csv_comments(path)
            table = pacsv.read_csv(path, read_options=pacsv.ReadOptions(skip_rows=skip))
        else:
            import pyarrow.parquet as pq
            table = pq.read_table(path)
            raw = table.schema.metadata or {}
            meta = {k.decode(errors='replace'): v.decode(errors='replace')
                    for k, v in raw.items() if not k.startswith(b'ARROW')}
    except (pa.ArrowInvalid, OSError) as exc:
        raise ParameterError(f'rig table {path} cannot be read: '
                             f'{str(exc).splitlines()[0]}') from None
    if table.num_rows == 0:
        raise ParameterError(f'rig table {path} holds no rows (columns: '
                             f'{", ".join(table.column_names) or "none"})')
    columns = {}
    for name, src in sources.items():
        if src is None:
            continue
        if src.column not in table.column_names:
            if name in OPTIONAL and src is DEFAULT_SOURCES[name]:
                continue
            raise ParameterError(
                f'{where}: no column {src.column!r} for {name} ({NAMES[name]} [{src.unit}]); '
                f'columns: {", ".join(table.column_names)}; other names go in a mapping file')
        col = table.column(src.column)
        if not (pa.types.is_floating(col.type) or pa.types.is_integer(col.type)):
            raise ParameterError(f'{where}: column {src.column!r} ({NAMES[name]} '
                                 f'[{src.unit}]) is not numeric ({col.type})')
        values = col.to_numpy(zero_copy_only=False).astype(np.float64)
        if col.null_count:
            values = np.where(np.asarray(col.is_null().to_numpy(zero_copy_only=False)),
                              np.nan, values)
        columns[name] = values * src.factor
    t = _checked(columns['t'], 't', where)
    _increasing(t, 't', where)
    _check_rate(t, where)
    return RigData(t=t, q=columns['q'], p=columns['p'], x=columns.get('x'),
                   source=f'table {path.name} ({table.num_rows} rows)', meta=meta)


# -- recordings -----------------------------------------------------------------------------

_FIELD = re.compile(r'([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?')


def _field_path(text: str, where: str) -> list[tuple[str, int | None]]:
    parts = []
    for part in text.split('.'):
        m = _FIELD.fullmatch(part)
        if not m:
            raise ParameterError(f'{where} = {text!r} is not a field path like data, '
                                 'fluid_pressure or position[0]')
        parts.append((m.group(1), None if m.group(2) is None else int(m.group(2))))
    return parts


def _field_value(msg: Any, path: list[tuple[str, int | None]]) -> float:
    value = msg
    for name, index in path:
        value = getattr(value, name)
        if index is not None:
            value = value[index]
    return float(value)


def _read_recording(path: Path, sources: dict[str, Source | None]) -> RigData:
    from mcap_ros2.decoder import DecoderFactory
    from valve_twin.io.mcap_reader import RecordingReader
    where = str(path)
    try:
        reader = RecordingReader(path)
    except RecordingError as exc:
        raise ParameterError(f'rig recording: {exc}') from None
    wanted = {name: src for name, src in sources.items() if src is not None and name != 't'}
    by_topic: dict[str, list[str]] = {}
    for name, src in wanted.items():
        by_topic.setdefault(src.topic, []).append(name)
    paths = {name: _field_path(src.field, f'{name}.field') for name, src in wanted.items()}
    raw: dict[str, tuple[list[int], list[float]]] = {name: ([], []) for name in wanted}
    factory = DecoderFactory()
    decoders = {}
    try:
        for msg in reader.messages(by_topic):
            if msg.topic not in decoders:
                decoders[msg.topic] = factory.decoder_for('cdr',
                                                          reader.schemas[msg.type_name])
            decoded = decoders[msg.topic](msg.data)
            for name in by_topic[msg.topic]:
                src = wanted[name]
                if src.stamp == 'header':
                    try:
                        stamp = decoded.header.stamp
                    except AttributeError:
                        raise ParameterError(
                            f'{where}: {src.topic} ({msg.type_name}) has no header stamp for '
                            f'{name}; give {name}.stamp: log in a mapping file') from None
                    ns = int(stamp.sec) * 10**9 + int(stamp.nanosec)
                else:
                    ns = msg.log_time_ns if src.stamp == 'log' else msg.publish_time_ns
                try:
                    value = _field_value(decoded, paths[name])
                except (AttributeError, IndexError, TypeError, ValueError):
                    raise ParameterError(
                        f'{where}: {src.topic} ({msg.type_name}) message {len(raw[name][0])} '
                        f'has no number at {src.field} for {name} ({NAMES[name]} '
                        f'[{src.unit}])') from None
                raw[name][0].append(ns)
                raw[name][1].append(value)
    except RecordingError as exc:
        raise ParameterError(f'rig recording: {exc}') from None
    topics = sorted(reader.channels)
    series_ns: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for name, (stamps, values) in raw.items():
        src = wanted[name]
        if not stamps:
            if name in OPTIONAL and src == DEFAULT_SOURCES[name]:
                continue
            held = 'holds no messages' if src.topic in topics else 'is not recorded'
            raise ParameterError(f'{where}: {src.topic} for {name} ({NAMES[name]} '
                                 f'[{src.unit}]) {held}; topics: {", ".join(topics) or "none"}')
        ns = np.asarray(stamps, dtype=np.int64)
        order = np.argsort(ns, kind='stable')
        series_ns[name] = (ns[order], np.asarray(values, dtype=np.float64)[order] * src.factor)
    origin = min(int(s[0][0]) for s in series_ns.values())
    series = {}
    for name, (ns, values) in series_ns.items():
        t = (ns - origin).astype(np.float64) * 1e-9
        label = f'{where}: {wanted[name].topic} ({name})'
        _checked(values, name, label)
        _increasing(t, f'the {wanted[name].stamp} time of {name}', label)
        series[name] = (t, values)
    _check_rate(series['p'][0], where)
    t, values, notes = align(series, where)
    if reader.integrity != 'complete':
        notes.insert(0, f'the recording is {reader.integrity}; read what it holds: '
                     + '; '.join(reader.problems))
    kind = 'bag' if reader.layout.bag is not None else 'recording'
    counts = ', '.join(f'{wanted[n].topic} {s[0].size}' for n, s in series.items())
    return RigData(t=t, q=values['q'], p=values['p'], x=values.get('x'),
                   rates={n: rate_hz(s[0]) for n, s in series.items()},
                   source=f'{kind} {path.name} ({counts})', notes=tuple(notes),
                   meta=_recording_meta(reader.files), series=series, t_origin_ns=origin)


def _recording_meta(files: list[Path]) -> dict[str, str]:
    """The metadata records of the files that have an index (name.key: value)."""
    from mcap.reader import make_reader
    meta = {}
    for file in files:
        try:
            with open(file, 'rb') as f:
                for record in make_reader(f).iter_metadata():
                    meta.update({f'{record.name}.{k}': v for k, v in record.metadata.items()})
        except Exception:                  # no summary (truncated): its metadata is lost
            continue
    return meta


def true_params(rig: RigData) -> dict[str, float] | None:
    """The true parameters a synthetic rig states in its metadata, else None."""
    text = rig.meta.get('true_params', rig.meta.get('valve_twin_rig.true_params'))
    return None if text is None else json.loads(text)
