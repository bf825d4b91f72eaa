"""Checks of the `valve-twin` options that run before anything is computed or written.

Standard library only, so that a verb refuses bad input before it imports numba, dask,
matplotlib or rclpy. Every check raises ParameterError with one line that names the
option, the value and its unit (main() prints it and exits with status 2).
"""

from __future__ import annotations

import ipaddress
import math
import os
from pathlib import Path
import re
import tempfile

from valve_twin.errors import ParameterError

FLOW_BOUND_LPM = 1e4
"""|Q| [L/min] of the offline verbs (the bound of a sweep's flows): 100 times the
paper's largest flow; beyond it the model leaves its physical range."""

MAX_SAMPLES = 50_000_000
"""Most output samples a run may hold in memory (t, x, v, p, Q: 40 B each, 2 GB): 2500 s
at the default 20 kHz."""

ROS_DOMAIN_IDS = (0, 232)
"""Valid ROS_DOMAIN_ID values with Fast DDS (its port formula overflows beyond 232)."""

MCAP_MAGIC = b'\x89MCAP0\r\n'


def finite(value: float, option: str, unit: str, *, lo: float | None = None,
           hi: float | None = None, lo_open: bool = False) -> float:
    """value if finite and within [lo, hi] ((lo, hi] with lo_open), else ParameterError."""
    shown = f'{option} = {value:g}{" " + unit if unit else ""}'
    if not math.isfinite(value):
        raise ParameterError(f'{shown} must be finite')
    if (lo is not None and (value <= lo if lo_open else value < lo)) or \
            (hi is not None and value > hi):
        lo_text = '-inf' if lo is None else f'{lo:g}'
        hi_text = 'inf' if hi is None else f'{hi:g}'
        raise ParameterError(f'{shown} must lie in {"(" if lo_open else "["}{lo_text}, '
                             f'{hi_text}{"]" if hi is not None else ")"}'
                             f'{" " + unit if unit else ""}')
    return value


def flow(value: float, option: str = '--q') -> float:
    """A flow rate [L/min] within +-FLOW_BOUND_LPM."""
    return finite(value, option, 'L/min', lo=-FLOW_BOUND_LPM, hi=FLOW_BOUND_LPM)


def flow_list(text: str, option: str = '--q') -> list[float]:
    """'2,4,8' -> [2.0, 4.0, 8.0] [L/min]: no empty item, each a number within the bound."""
    items = [s.strip() for s in text.split(',')]
    if not text.strip() or '' in items:
        raise ParameterError(f'{option} {text!r}: an empty item; expected comma-separated '
                             'flow rates in L/min, e.g. 2,4,8')
    values = []
    for item in items:
        try:
            values.append(float(item))
        except ValueError:
            raise ParameterError(f'{option} expects comma-separated numbers in L/min, got '
                                 f'{item!r} in {text!r}') from None
    return [flow(v, option) for v in values]


def sample_count(duration: float, rate: float, option: str = '--duration, --rate') -> int:
    """duration [s] * rate [Hz] + 1 output samples, at most MAX_SAMPLES."""
    count = duration * rate + 1
    if count > MAX_SAMPLES:
        raise ParameterError(
            f'{option}: {duration:g} s at {rate:g} Hz is {count:.3g} output samples, more '
            f'than the {MAX_SAMPLES:.3g} a run may hold in memory (2 GB); shorten the run'
            + (' or lower the rate' if '--rate' in option else ''))
    return int(count)


def nonempty_path(text: str, option: str) -> Path:
    """Path(text), unless text is empty (Path('') would be the working directory)."""
    if not text or not text.strip():
        raise ParameterError(f'{option} {text!r}: an empty path')
    return Path(text)


def input_file(text: str, option: str) -> Path:
    """An existing, readable regular file."""
    path = nonempty_path(text, option)
    if path.is_dir():
        raise ParameterError(f'{option} {text}: a directory, not a file')
    if not path.exists():
        raise ParameterError(f'{option} {text}: no such file')
    try:
        with open(path, 'rb'):
            pass
    except OSError as exc:
        raise ParameterError(f'{option} {text}: cannot read it: {exc.strerror}') from None
    return path


def _writable_dir(path: Path, shown: str) -> None:
    """Whether files can be created under path (created later if missing): the nearest
    existing ancestor must be a directory in which a file can be made (probed with an
    unnamed temporary file: nothing is left behind)."""
    ancestor = path if path.is_absolute() else Path.cwd() / path
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise ParameterError(f'{shown}: cannot write there: {ancestor} is not a directory')
    try:
        with tempfile.TemporaryFile(dir=ancestor):
            pass
    except OSError as exc:
        raise ParameterError(f'{shown}: cannot write in {ancestor}: '
                             f'{exc.strerror or exc}') from None


def output_file(text: str, option: str, *, suffixes: tuple[str, ...] | None = None,
                overwrite: bool = True, shown: str | None = None) -> Path:
    """A file that can be written (its folder is made if missing); not a directory; with
    one of suffixes when given; not an existing file unless overwrite. Messages start
    with `shown` (default: the option and the path)."""
    shown = shown or f'{option} {text}'
    if not text or not text.strip():
        raise ParameterError(f'{shown}: an empty path' if shown != f'{option} {text}'
                             else f'{option} {text!r}: an empty path')
    path = Path(text)
    if path.is_dir() or text.endswith(os.sep):
        raise ParameterError(f'{shown}: a directory, not a file')
    if suffixes is not None and path.suffix.lower() not in suffixes:
        raise ParameterError(f'{shown}: use a {" or ".join(suffixes)} file')
    if path.exists() and not overwrite:
        raise ParameterError(f'{shown}: the file exists (never overwritten)')
    _writable_dir(path.parent, shown)
    return path


def output_dir(text: str, option: str) -> Path:
    """A directory that exists or can be made, and in which files can be written."""
    path = nonempty_path(text, option)
    if path.exists() and not path.is_dir():
        raise ParameterError(f'{option} {text}: not a directory')
    _writable_dir(path, f'{option} {text}')
    return path


def figure_file(text: str, option: str = '--plot') -> Path:
    """A writable figure file whose suffix names a format matplotlib writes."""
    path = nonempty_path(text, option)
    suffix = path.suffix[1:].lower()
    from matplotlib.backend_bases import FigureCanvasBase   # no pyplot, no backend
    formats = sorted(FigureCanvasBase.get_supported_filetypes())
    if suffix not in formats:
        what = f'format {suffix!r} is unknown' if suffix else 'no format in the name'
        raise ParameterError(f'{option} {text}: {what}; use one of {", ".join(formats)}')
    return output_file(text, option)


def recording(text: str, option: str) -> list[Path]:
    """A recording that can be read: a bag directory, an MCAP file (the first of a split
    names the split), or the base name of a split series."""
    nonempty_path(text, option)
    from valve_twin.io.mcap_reader import recording_files
    from valve_twin.errors import RecordingError
    try:
        files = recording_files(text)
    except RecordingError:
        where = 'no bag there (a directory without .mcap files)' if Path(text).is_dir() \
            else 'no recording there'
        raise ParameterError(f'{option} {text}: {where}') from None
    for path in files:
        if path.is_dir():
            raise ParameterError(f'{option} {path}: a directory, not an MCAP file')
        try:
            with open(path, 'rb') as f:
                head = f.read(len(MCAP_MAGIC))
        except OSError as exc:
            raise ParameterError(f'{option} {path}: cannot read it: {exc.strerror}') from None
        if head != MCAP_MAGIC:
            raise ParameterError(f'{option} {path}: not an MCAP file (bad magic bytes)')
    return files


def new_recording(text: str, option: str, *, split: bool = False) -> Path:
    """A recording that can be created: a bag directory (a path without the .mcap suffix)
    that does not exist yet, or a bare .mcap file that does not exist (nor, split, an
    existing part <stem>_<n>.mcap)."""
    if text and text.strip() and Path(text).suffix.lower() != '.mcap':
        path = Path(text)
        if path.exists():
            what = 'the bag' if path.is_dir() else 'a file of that name'
            raise ParameterError(f'{option} {text}: {what} exists (never overwritten; a bag '
                                 'is a new directory)')
        _writable_dir(path.parent, f'{option} {text}')
        return path
    path = output_file(text, option, overwrite=False)
    if split:
        taken = sorted(path.parent.glob(f'{path.stem}_*{path.suffix}'))
        if taken:
            raise ParameterError(f'{option} {text}: the split recording exists: {taken[0]} '
                                 '(never overwritten)')
    return path


def rerun_save_target(spec: str, option: str = '--rerun') -> None:
    """A save:PATH sink: PATH must be a writable file (other sinks open nothing here)."""
    kind, _, target = spec.partition(':')
    if kind == 'save' and target:
        output_file(target, option, shown=f'{option} {spec}')


_HOST_LABEL = re.compile(r'(?!-)[A-Za-z0-9-]{1,63}(?<!-)')


def scheduler_address(text: str, option: str = '--scheduler') -> str:
    """tcp://HOST:PORT or tls://HOST:PORT with a valid host name or IP and port 1-65535."""
    scheme, sep, rest = text.partition('://')
    if not sep or scheme not in ('tcp', 'tls'):
        raise ParameterError(f'{option} {text}: use tcp://HOST:PORT (or tls://HOST:PORT)')
    host, colon, port = rest.rpartition(':')
    if not colon or not port.isdigit() or not 0 < int(port) < 65536:
        raise ParameterError(f'{option} {text}: the port must be a number in 1..65535 '
                             '(tcp://HOST:PORT)')
    if host.startswith('[') and host.endswith(']'):
        try:
            ipaddress.IPv6Address(host[1:-1])
        except ValueError:
            raise ParameterError(f'{option} {text}: {host} is not an IPv6 address') from None
        return text
    if re.fullmatch(r'[0-9.]+', host):
        try:
            ipaddress.IPv4Address(host)
        except ValueError:
            raise ParameterError(f'{option} {text}: {host} is not an IPv4 address') from None
        return text
    if not host or len(host) > 253 or not all(_HOST_LABEL.fullmatch(label)
                                              for label in host.split('.')):
        raise ParameterError(f'{option} {text}: {host!r} is not a host name')
    return text


def domain_id(value: int, option: str = '--domain-id') -> int:
    lo, hi = ROS_DOMAIN_IDS
    if not lo <= value <= hi:
        raise ParameterError(f'{option} = {value} must lie in {lo}..{hi} (ROS domain ids of '
                             'Fast DDS)')
    return value


def workers(value: int | None, option: str = '--workers') -> int | None:
    """A local cluster's worker count: 1 to 4 per core of this machine."""
    if value is None:
        return None
    most = 4 * (os.cpu_count() or 1)
    if not 1 <= value <= most:
        raise ParameterError(f'{option} = {value} must lie in 1..{most} (4 worker '
                             f'processes per core of the {os.cpu_count()} here)')
    return value


def cluster(scheduler: str | None, n_workers: int | None) -> None:
    """--scheduler and --workers of a verb that runs on dask: a valid address, a valid
    worker count, and not both (a scheduler has its own workers)."""
    workers(n_workers)
    if scheduler is None:
        return
    scheduler_address(scheduler)
    if n_workers is not None:
        raise ParameterError(f'--workers {n_workers}: the scheduler {scheduler} has its own '
                             'workers (--workers is for the local cluster)')


def topic_list(text: str | None, option: str) -> str | None:
    """Comma-separated topic names with no empty item (None: the option not given)."""
    if text is None:
        return None
    items = [t.strip() for t in text.split(',')]
    if '' in items:
        raise ParameterError(f'{option} {text!r}: an empty topic name; expected '
                             'comma-separated topics, e.g. /valve/telemetry,/valve/chatter')
    return text


def ros_namespace(text: str, option: str) -> str:
    """A ROS 2 namespace: absolute, tokens of letters, digits and underscores (not starting
    with a digit), separated by single slashes."""
    import re
    if not re.fullmatch(r'(/[A-Za-z_][A-Za-z0-9_]*)+', text):
        raise ParameterError(f'{option} {text!r}: not a ROS namespace (absolute, like '
                             '/damper/compression: letters, digits, underscores)')
    return text
