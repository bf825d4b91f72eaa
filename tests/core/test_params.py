"""ValveParams: the paper's defaults, validation with clear messages, overrides."""

from __future__ import annotations

import dataclasses
import math

import pytest

from valve_twin.core.params import (
    describe, field_specs, parse_assignments, ValveParams, with_overrides)
from valve_twin.errors import ParameterError

# Appendix A of the paper (Tab.) and the stops of Sec. 3B.
PAPER_APPENDIX_A = {
    'mass': 6.8768e-4, 'spring_stiffness': 200.0, 'impact_stiffness': 1e10, 'damping': 10.0,
    'pretension': 0.35, 'pressure_area': 7.2150e-5, 'bleed_area': 2.7e-6,
    'cd_valve_max': 0.6, 'cd_bleed_max': 0.6, 'momentum_coefficient': 0.3,
    'density': 830.0, 'compressibility': 7.6e-10, 'viscosity': 2.3e-5,
    'control_volume': 1e-4, 'lift_min': 0.0, 'lift_max': 1.7e-3,
}


def test_defaults_are_the_papers_appendix_a():
    params = ValveParams()
    for name, value in PAPER_APPENDIX_A.items():
        assert getattr(params, name) == value, name


def test_every_field_has_unit_source_and_bounds_metadata():
    for spec in field_specs():
        assert spec.source, spec.name
        assert spec.doc, spec.name
        assert spec.choices is not None or spec.min is not None, spec.name
        assert spec.check(spec.default) == spec.default


def test_calibrated_perimeter_is_the_documented_value():
    params = ValveParams()
    assert params.perimeter == pytest.approx(0.226, abs=0.001)
    assert params.valve_diameter == pytest.approx(math.sqrt(4 * 7.215e-5 / math.pi))
    assert 'calibrated' in next(s for s in field_specs() if s.name == 'flow_area_factor').source


@pytest.mark.parametrize('name, value, fragments', [
    ('mass', -1.0, ['mass', '-1', 'kg', '(0, 10]']),
    ('mass', 0.0, ['mass', 'kg']),
    ('damping', float('nan'), ['damping', 'finite']),
    ('bleed_area', float('inf'), ['bleed_area', 'finite']),
    ('cd_valve_max', 1.5, ['cd_valve_max', '1.5']),
    ('compressibility', -7.6e-10, ['compressibility', '1/Pa']),
    ('pretension', True, ['pretension', 'real number', 'N']),
    ('pretension', '0.3', ['pretension', 'real number']),
    ('discharge_law', 'laminar', ['discharge_law', 'constant', 'tanh']),
])
def test_invalid_values_are_refused_naming_field_value_and_unit(name, value, fragments):
    with pytest.raises(ParameterError) as info:
        ValveParams(**{name: value})
    for fragment in fragments:
        assert fragment in str(info.value)


def test_stops_must_be_ordered():
    with pytest.raises(ParameterError, match='lift_max'):
        ValveParams(lift_min=1e-3, lift_max=1e-3)


def test_params_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        ValveParams().mass = 1.0


def test_overrides_parse_types_and_validate():
    overrides = parse_assignments(['mass=0.0105', 'discharge_law=tanh'])
    assert overrides == {'mass': 0.0105, 'discharge_law': 'tanh'}
    params = with_overrides(ValveParams(), overrides)
    assert params.mass == 0.0105 and params.discharge_law == 'tanh'
    with pytest.raises(ParameterError, match='unknown parameter'):
        parse_assignments(['mas=1'])
    with pytest.raises(ParameterError, match='not a number'):
        parse_assignments(['mass=heavy'])
    with pytest.raises(ParameterError, match='name=value'):
        parse_assignments(['mass'])
    with pytest.raises(ParameterError, match='unknown'):
        ValveParams().replace(weight=1.0)


def test_describe_lists_every_field_with_value_unit_bounds_source():
    table = describe(ValveParams(mass=0.02))
    assert list(table) == [s.name for s in field_specs()]
    assert table['mass']['value'] == 0.02 and table['mass']['default'] == 6.8768e-4
    for entry in table.values():
        assert {'value', 'unit', 'min', 'max', 'source'} <= set(entry)
