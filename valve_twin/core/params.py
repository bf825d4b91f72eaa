"""Valve model parameters: the one source of truth for every default, unit, bound and source.

Pure module (standard library only). Every other layer (ROS parameter declarations, the
`valve-twin params` command, sweeps, docs) derives what it needs from `ValveParams`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Iterator, Mapping, Self

from valve_twin.errors import ParameterError

LPM = 1.0 / 60000.0
"""1 L/min in m^3/s: flows are SI everywhere but on command lines and in tables."""

PAPER_VALVE = 'paper, App. A, Tab. A-1'
PAPER_OIL = 'paper, App. A, Tab. A-2'
PAPER_STOPS = 'paper, Sec. 3B (stops at x1 = 0 mm and x2 = 1.7 mm)'
DISCHARGE_LAWS = ('constant', 'tanh')


@dataclasses.dataclass(frozen=True)
class FieldSpec:
    """Metadata of one parameter: unit, closed/open bounds, symbol, source, description."""

    name: str
    default: Any
    unit: str
    symbol: str
    source: str
    doc: str
    min: float | None = None
    max: float | None = None
    min_open: bool = False
    choices: tuple[str, ...] | None = None
    text: bool = False          #: a free string (a file path, a list written as text)

    def check(self, value: Any) -> Any:
        """Return `value` if it is admissible, else raise ParameterError naming field and unit."""
        if self.text:
            if not isinstance(value, str):
                raise ParameterError(f'{self.name} = {value!r} must be a string')
            return value
        if self.choices is not None:
            if value not in self.choices:
                raise ParameterError(
                    f'{self.name} = {value!r} is not one of {", ".join(self.choices)}')
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(
                f'{self.name} = {value!r} must be a real number in {self.unit or "(no unit)"}')
        value = float(value)
        if not math.isfinite(value):
            raise ParameterError(f'{self.name} = {value} {self.unit} must be finite')
        too_low = self.min is not None and (
            value <= self.min if self.min_open else value < self.min)
        too_high = self.max is not None and value > self.max
        if too_low or too_high:
            raise ParameterError(
                f'{self.name} = {value:g} {self.unit} is out of bounds: '
                f'must lie in {self.bounds_text()}')
        return value

    def bounds_text(self) -> str:
        """Human-readable interval, e.g. '(0, 10] kg'."""
        lo = '-inf' if self.min is None else f'{self.min:g}'
        hi = 'inf' if self.max is None else f'{self.max:g}'
        return f'{"(" if self.min_open else "["}{lo}, {hi}] {self.unit}'.rstrip()


def param_field(default: Any, unit: str, symbol: str, source: str, doc: str, *,
                min: float | None = None, max: float | None = None, min_open: bool = False,
                choices: tuple[str, ...] | None = None, text: bool = False) -> Any:
    """A dataclass field carrying its unit, bounds, symbol, source and description."""
    meta = dict(unit=unit, symbol=symbol, source=source, doc=doc, min=min, max=max,
                min_open=min_open, choices=choices, text=text)
    return dataclasses.field(default=default, metadata=meta)


def checked_node_names(text: str, field: str) -> tuple[str, ...]:
    """`contract.node_names` of a config's text field; ParameterError naming the field."""
    from valve_twin.contract import node_names
    try:
        return node_names(text)
    except ValueError as exc:
        raise ParameterError(f'{field}: {exc}') from None


def validate_fields(instance: Any) -> None:
    """Check (and normalise to float) every field of a frozen parameter dataclass."""
    for spec in field_specs(type(instance)):
        object.__setattr__(instance, spec.name, spec.check(getattr(instance, spec.name)))


#: d_v read literally: the diameter of a circle of area A_p [m] (about 9.585 mm).
LITERAL_VALVE_DIAMETER = math.sqrt(4.0 * 7.2150e-5 / math.pi)


class CheckedFields:
    """Base of the frozen parameter dataclasses: every field is checked against its
    metadata on construction (a subclass adds cross-field checks after
    ``super().__post_init__()``), and ``replace`` returns a validated copy."""

    def __post_init__(self) -> None:
        validate_fields(self)

    def replace(self, **changes: Any) -> Self:
        """Validated copy with some fields changed; unknown names raise ParameterError."""
        return replace_checked(self, changes)


@dataclasses.dataclass(frozen=True)
class ValveParams(CheckedFields):
    """Parameters of the relief-valve model (SI units), validated on construction.

    Defaults are the paper's Appendix A; the quantities the paper omits are documented
    choices or calibrations (see ``docs/model.md``). Only the perimeter product
    ``S = flow_area_factor * pi * valve_diameter`` enters the equations.
    """

    mass: float = param_field(6.8768e-4, 'kg', 'm', PAPER_VALVE, 'poppet mass',
                              min=0.0, max=10.0, min_open=True)
    spring_stiffness: float = param_field(200.0, 'N/m', 'k', PAPER_VALVE, 'valve spring stiffness',
                                          min=0.0, max=1e7)
    impact_stiffness: float = param_field(1e10, 'N/m', 'k_i', PAPER_VALVE,
                                          'penalty stiffness of the seat and the upper stop',
                                          min=0.0, max=1e13, min_open=True)
    damping: float = param_field(10.0, 'N s/m', 'c', PAPER_VALVE, 'viscous damping of the poppet',
                                 min=0.0, max=1e5)
    pretension: float = param_field(0.35, 'N', 'F_0', PAPER_VALVE, 'spring pretension (preload)',
                                    min=0.0, max=1e4)
    pressure_area: float = param_field(7.2150e-5, 'm^2', 'A_p', PAPER_VALVE,
                                       'area on which the upstream pressure acts',
                                       min=0.0, max=0.1, min_open=True)
    bleed_area: float = param_field(2.7e-6, 'm^2', 'A_b', PAPER_VALVE, 'bleed orifice section',
                                    min=0.0, max=0.01)
    cd_valve_max: float = param_field(0.6, '', 'C_d,max,v', PAPER_VALVE,
                                      'discharge coefficient of the valve opening (maximum)',
                                      min=0.0, max=1.0, min_open=True)
    cd_bleed_max: float = param_field(0.6, '', 'C_d,max,b', PAPER_VALVE,
                                      'discharge coefficient of the bleed orifice (maximum)',
                                      min=0.0, max=1.0, min_open=True)
    momentum_coefficient: float = param_field(0.3, '', 'C_f', PAPER_VALVE,
                                              'share of jet momentum transferred to the poppet',
                                              min=0.0, max=2.0)
    density: float = param_field(830.0, 'kg/m^3', 'rho_0', PAPER_OIL,
                                 'oil density (constant: docs/model.md#fluid)',
                                 min=1.0, max=5000.0)
    compressibility: float = param_field(7.6e-10, '1/Pa', 'beta_0', PAPER_OIL,
                                         'oil compressibility (constant: docs/model.md#fluid)',
                                         min=0.0, max=1e-6, min_open=True)
    viscosity: float = param_field(2.3e-5, 'm^2/s', 'nu', PAPER_OIL,
                                   'kinematic viscosity (used by the tanh discharge law only)',
                                   min=0.0, max=0.1, min_open=True)
    control_volume: float = param_field(1e-4, 'm^3', 'V', PAPER_OIL,
                                        'upstream control volume', min=0.0, max=1.0, min_open=True)
    lift_min: float = param_field(0.0, 'm', 'x_1', PAPER_STOPS, 'seat position (lower stop)',
                                  min=-0.1, max=0.1)
    lift_max: float = param_field(1.7e-3, 'm', 'x_2', PAPER_STOPS, 'upper stop (maximum lift)',
                                  min=-0.1, max=0.1)
    valve_diameter: float = param_field(
        LITERAL_VALVE_DIAMETER, 'm', 'd_v',
        'choice: diameter of a circle of area A_p, sqrt(4 A_p / pi) (docs/model.md#perimeter)',
        'valve seat diameter; only alpha * pi * d_v enters the model',
        min=0.0, max=1.0, min_open=True)
    flow_area_factor: float = param_field(
        7.5, '', 'alpha',
        'calibrated: S = alpha pi d_v = 0.226 m fitted to Tab. 2 and the 2100-2900 Hz band '
        '(docs/model.md#perimeter)',
        'flow-area proportionality factor of the opening A_v = alpha pi d_v x',
        min=0.0, max=100.0, min_open=True)
    discharge_law: str = param_field(
        'constant', '', 'C_d(lambda)',
        "choice: constant C_d = C_d,max as the paper's closed-form equilibria assume "
        '(docs/model.md#discharge)',
        "'constant' or 'tanh': C_d = C_d,max tanh(2 lambda / lambda_crit)",
        choices=DISCHARGE_LAWS)
    critical_flow_number: float = param_field(
        1000.0, '', 'lambda_crit',
        'literature: MapleSim Orifice / Borutzky et al. (docs/model.md#discharge)',
        'critical flow number of the tanh discharge law', min=0.0, max=1e6, min_open=True)
    pressure_regularisation: float = param_field(
        10.0, 'Pa', 'p_r',
        'choice: C1 cubic below |p| = p_r, exact root above (docs/model.md#regularisation)',
        'pressure below which the orifice square root is replaced by a smooth odd cubic',
        min=0.0, max=1e5, min_open=True)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.lift_max <= self.lift_min:
            raise ParameterError(
                f'lift_max = {self.lift_max:g} m must exceed lift_min = {self.lift_min:g} m')

    @property
    def perimeter(self) -> float:
        """Effective perimeter S = alpha pi d_v [m]; A_v = S x."""
        return self.flow_area_factor * math.pi * self.valve_diameter

    @property
    def stroke(self) -> float:
        """Travel between the stops, x_2 - x_1 [m]."""
        return self.lift_max - self.lift_min


def replace_checked(instance: Any, changes: Mapping[str, Any]) -> Any:
    """Validated copy of a parameter dataclass; unknown names raise ParameterError."""
    unknown = set(changes) - set(field_names(type(instance)))
    if unknown:
        raise ParameterError(f'unknown parameter(s): {", ".join(sorted(unknown))}')
    return dataclasses.replace(instance, **changes)


def field_specs(cls: type = ValveParams) -> Iterator[FieldSpec]:
    """Yield the FieldSpec of every field of a parameter dataclass, in declaration order."""
    for f in dataclasses.fields(cls):
        yield FieldSpec(name=f.name, default=f.default, **f.metadata)


def field_names(cls: type = ValveParams) -> tuple[str, ...]:
    """Names of all fields, in declaration order."""
    return tuple(f.name for f in dataclasses.fields(cls))


def parse_value(name: str, text: str, cls: type = None) -> Any:
    """Convert a command-line string to the type of field `name` of cls (default ValveParams)."""
    specs = {s.name: s for s in field_specs(cls or ValveParams)}
    if name not in specs:
        raise ParameterError(
            f'unknown parameter {name!r}; known: {", ".join(specs)}')
    if specs[name].choices is not None or specs[name].text:
        return text
    try:
        return float(text)
    except ValueError:
        raise ParameterError(
            f'{name} = {text!r} is not a number (unit {specs[name].unit or "none"})') from None


def parse_assignments(items: list[str] | None) -> dict[str, Any]:
    """Parse ['mass=0.01', 'discharge_law=tanh'] into a dict of typed values."""
    out: dict[str, Any] = {}
    for item in items or []:
        name, sep, text = item.partition('=')
        if not sep or not name.strip():
            raise ParameterError(f'expected name=value, got {item!r}')
        out[name.strip()] = parse_value(name.strip(), text.strip())
    return out


def with_overrides(params: ValveParams, overrides: Mapping[str, Any]) -> ValveParams:
    """Validated copy of `params` with `overrides` applied."""
    return params.replace(**dict(overrides))


def describe(params: ValveParams) -> dict[str, dict[str, Any]]:
    """Every parameter as {name: {value, unit, min, max, source, symbol, doc, ...}}."""
    out: dict[str, dict[str, Any]] = {}
    for spec in field_specs(type(params)):
        entry = {'value': getattr(params, spec.name), 'unit': spec.unit, 'min': spec.min,
                 'max': spec.max, 'min_open': spec.min_open, 'source': spec.source,
                 'symbol': spec.symbol, 'doc': spec.doc, 'default': spec.default}
        if spec.choices is not None:
            entry['choices'] = list(spec.choices)
        out[spec.name] = entry
    return out
