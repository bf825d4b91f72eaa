"""A parameter sweep as data: the grid, the flows, the run settings, and each case's key.

Pure module. A spec (YAML, or the sweep command's flags)::

    duration: 0.2            # [s] each run, from rest
    rtol: 1.0e-6
    indicators: false        # true: Lyapunov exponents for sustained cases (costly)
    equilibria: true         # false: no equilibrium figures (half a case's cost; a map
                             # of classes does not need them)
    flows_lpm: [10, 50, 100, 500]   # or 'log:1:500:100' (100 flows, geometric)
    base: {damping: 12.0}    # overrides applied to every case
    grid:                    # every combination of these values
      mass: [0.0005, 0.0105, 0.0205]   # or '0.0005:0.0305:1000' (1000 masses, linear)
      pretension: [0.35, 30.0]

Every name is a ValveParams field and every value is checked against its bounds before
anything runs. A case's key hashes its full parameter set, flow, duration, tolerance and
the code that computes it (CODE_FILES: the whole package), so a cached result is reused
only for the same question asked of the same code.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from valve_twin import __version__
from valve_twin.core.params import ValveParams
from valve_twin.errors import ParameterError
from valve_twin.studies.defaults import DEFAULT_DURATION, DEFAULT_RTOL

PACKAGE = Path(__file__).resolve().parents[1]
CODE_FILES = ('**/*.py',)
"""The sources whose bytes enter the cache key: the whole package (a result depends on the
model, the integrator, the indicators, the classification and the row format; hashing
everything cannot miss one, at the price of recomputing after unrelated edits)."""


@dataclasses.dataclass(frozen=True)
class Case:
    """One run of a sweep: parameter overrides and a flow rate [L/min]."""

    overrides: dict[str, float]
    q_lpm: float
    duration: float
    rtol: float
    trace_hz: float = 0.0        #: > 0: also the largest lift per 1/trace_hz s (maps)
    indicators: bool = False     #: Lyapunov exponents for sustained cases (periodic/chaotic)
    equilibria: bool = True      #: the equilibrium's figures (about half a case's cost)

    @property
    def label(self) -> str:
        parts = [f'{k}={v:g}' for k, v in self.overrides.items()]
        return ' '.join(parts + [f'Q={self.q_lpm:g} L/min'])

    def key(self, code: str) -> str:
        """Cache key: the full parameters, flow, duration, rtol and the code version."""
        params = {**dataclasses.asdict(ValveParams()), **self.overrides}   # (unvalidated:
        # a case with a bad value gets a key too, and its error is what is cached)
        text = json.dumps({'params': params, 'q_lpm': self.q_lpm, 'duration': self.duration,
                           'rtol': self.rtol, 'trace_hz': self.trace_hz,
                           'indicators': self.indicators, 'equilibria': self.equilibria,
                           'code': code},
                          sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:24]


MAX_RANGE_COUNT = 100_000      #: values one range may expand to


def expand_values(text: str | float, what: str) -> tuple[float, ...]:
    """The values of one grid axis or of the flows: a number, a comma-separated list, a
    linear range START:STOP:COUNT (both ends included) or a geometric one
    log:START:STOP:COUNT (START, STOP > 0); ParameterError starting with `what` (the
    option and the value as given) otherwise."""
    if not isinstance(text, str):
        return (float(text),)
    body = text.strip()
    spacing = 'linear'
    if body.startswith('log:'):
        spacing, body = 'log', body[4:]
    parts = [t.strip() for t in body.split(':')]
    if len(parts) == 1 and spacing == 'linear':
        items = [t.strip() for t in body.split(',')]
        if '' in items:
            raise ParameterError(f'{what}: an empty item')
        try:
            return tuple(float(t) for t in items)
        except ValueError:
            raise ParameterError(f'{what}: not a number, a list, START:STOP:COUNT '
                                 'or log:START:STOP:COUNT') from None
    if len(parts) != 3:
        raise ParameterError(f'{what}: a range is START:STOP:COUNT (or '
                             'log:START:STOP:COUNT)')
    try:
        start, stop = float(parts[0]), float(parts[1])
        count = int(parts[2])
    except ValueError:
        raise ParameterError(f'{what}: START and STOP numbers, COUNT a whole '
                             'number') from None
    if not (math.isfinite(start) and math.isfinite(stop)) or not 1 <= count <= MAX_RANGE_COUNT:
        raise ParameterError(f'{what}: finite ends and a COUNT in '
                             f'1..{MAX_RANGE_COUNT}')
    if spacing == 'log':
        if start <= 0 or stop <= 0:
            raise ParameterError(f'{what}: a log range needs START and STOP > 0')
        values = np.geomspace(start, stop, count)
    else:
        values = np.linspace(start, stop, count)
    return tuple(float(v) for v in values)


@dataclasses.dataclass(frozen=True)
class SweepSpec:
    """The grid (name -> values), the flows [L/min], fixed overrides, run settings."""

    grid: dict[str, tuple[float, ...]]
    flows_lpm: tuple[float, ...]
    base: dict[str, float] = dataclasses.field(default_factory=dict)
    duration: float = DEFAULT_DURATION
    rtol: float = DEFAULT_RTOL
    indicators: bool = False
    equilibria: bool = True

    def __post_init__(self) -> None:
        if not self.flows_lpm:
            raise ParameterError('a sweep needs at least one flow rate (flows_lpm / --q)')
        for q in self.flows_lpm:
            if not (math.isfinite(q) and 0 <= q <= 1e4):
                raise ParameterError(f'flow {q} L/min must lie in [0, 10000]')
        if not (math.isfinite(self.duration) and 1e-3 <= self.duration <= 60):
            raise ParameterError(f'duration = {self.duration} s must lie in [0.001, 60]')
        if not 1e-12 <= self.rtol <= 1e-3:
            raise ParameterError(f'rtol = {self.rtol} must lie in [1e-12, 1e-3]')
        for name, values in self.grid.items():
            if not values:
                raise ParameterError(f'grid {name}: no values')
        for overrides in self._combinations():
            ValveParams().replace(**overrides)           # names and bounds: ParameterError

    def _combinations(self):
        names = list(self.grid)
        for values in itertools.product(*(self.grid[n] for n in names)):
            yield {**self.base, **dict(zip(names, values, strict=True))}

    def cases(self) -> list[Case]:
        """Every combination of the grid, each at every flow (grid order, then flow)."""
        return [Case(overrides, float(q), self.duration, self.rtol,
                     indicators=self.indicators, equilibria=self.equilibria)
                for overrides in self._combinations() for q in self.flows_lpm]

    def as_dict(self) -> dict[str, Any]:
        return {'grid': {k: list(v) for k, v in self.grid.items()},
                'flows_lpm': list(self.flows_lpm), 'base': dict(self.base),
                'duration': self.duration, 'rtol': self.rtol, 'indicators': self.indicators,
                'equilibria': self.equilibria}


def spec_from_mapping(data: dict[str, Any]) -> SweepSpec:
    """A SweepSpec from a parsed YAML mapping (ParameterError on unknown keys or types)."""
    known = {'grid', 'flows_lpm', 'base', 'duration', 'rtol', 'indicators', 'equilibria'}
    if not isinstance(data, dict) or set(data) - known:
        extra = sorted(set(data) - known) if isinstance(data, dict) else data
        raise ParameterError(f'sweep spec: unknown keys {extra}; use {sorted(known)}')
    try:
        grid = {str(k): tuple(v for item in (vals if isinstance(vals, (list, tuple))
                                             else [vals])
                              for v in expand_values(item, f'grid {k}: {item!r}'))
                for k, vals in (data.get('grid') or {}).items()}
        flows_in = data.get('flows_lpm') or []
        flows = tuple(v for item in (flows_in if isinstance(flows_in, (list, tuple))
                                     else [flows_in])
                      for v in expand_values(item, f'flows_lpm: {item!r}'))
        base = {str(k): float(v) for k, v in (data.get('base') or {}).items()}
        return SweepSpec(grid, flows, base, float(data.get('duration', DEFAULT_DURATION)),
                         float(data.get('rtol', DEFAULT_RTOL)),
                         bool(data.get('indicators', False)),
                         bool(data.get('equilibria', True)))
    except (TypeError, ValueError, AttributeError) as exc:
        raise ParameterError(f'sweep spec: {exc}') from None


def load_spec(path: str | Path) -> SweepSpec:
    """Read a YAML sweep spec (ParameterError if missing or malformed)."""
    try:
        data = yaml.safe_load(Path(path).read_text(encoding='utf-8'))
    except UnicodeDecodeError:
        raise ParameterError(f'sweep spec {path}: not a YAML file (not UTF-8 text)') from None
    except OSError as exc:
        raise ParameterError(f'sweep spec {path}: {exc.strerror or exc}') from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f' at line {mark.line + 1}' if mark is not None else ''
        raise ParameterError(f'sweep spec {path}: not valid YAML '
                             f'({getattr(exc, "problem", None) or type(exc).__name__}'
                             f'{where})') from None
    if not isinstance(data, dict):
        raise ParameterError(f'sweep spec {path}: expected a mapping of grid, flows_lpm, '
                             f'base, duration, rtol, indicators, equilibria; got '
                             f'{"an empty file" if data is None else type(data).__name__}')
    return spec_from_mapping(data)


def code_version() -> str:
    """The package version and a hash of the sources in CODE_FILES."""
    digest = hashlib.sha256()
    for pattern in CODE_FILES:
        for path in sorted(PACKAGE.glob(pattern)):
            digest.update(str(path.relative_to(PACKAGE)).encode())
            digest.update(path.read_bytes())
    return f'{__version__}+{digest.hexdigest()[:12]}'
