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


def spec(**kw):
    """A FieldSpec of a made-up field 'width' [m] (other fields as given)."""
    from valve_twin.core.params import FieldSpec
    base = dict(name='width', default=1.0, unit='m', symbol='w', source='test', doc='test')
    return FieldSpec(**{**base, **kw})


def test_bounds_are_closed_unless_min_open_and_max_is_always_closed():
    closed = spec(min=0.0, max=2.0)
    assert closed.check(0.0) == 0.0 and closed.check(2.0) == 2.0
    for value in (-1e-12, 2.0 + 1e-12):
        with pytest.raises(ParameterError, match='out of bounds'):
            closed.check(value)
    half_open = spec(min=0.0, max=2.0, min_open=True)
    assert half_open.check(1e-300) == 1e-300
    with pytest.raises(ParameterError, match=r'width = 0 m is out of bounds: must lie in '
                                             r'\(0, 2\] m'):
        half_open.check(0.0)
    unbounded = spec()
    assert unbounded.check(-1e300) == -1e300 and unbounded.check(1e300) == 1e300


def test_check_returns_a_float_and_names_field_value_and_unit():
    assert spec().check(3) == 3.0 and isinstance(spec().check(3), float)
    with pytest.raises(ParameterError, match=r"^width = '3' must be a real number in m$"):
        spec().check('3')
    with pytest.raises(ParameterError, match=r'^width = True must be a real number in m$'):
        spec().check(True)
    with pytest.raises(ParameterError, match=r'must be a real number in \(no unit\)$'):
        spec(unit='').check(None)
    with pytest.raises(ParameterError, match=r'^width = inf m must be finite$'):
        spec().check(float('inf'))
    with pytest.raises(ParameterError, match=r'^width = 3 m is out of bounds: must lie in '
                                             r'\[0, 2\] m$'):
        spec(min=0.0, max=2.0).check(3.0)


def test_bounds_text_of_open_closed_and_missing_bounds():
    assert spec(min=0.0, max=10.0, min_open=True).bounds_text() == '(0, 10] m'
    assert spec(min=-0.5, max=1e-6).bounds_text() == '[-0.5, 1e-06] m'
    assert spec().bounds_text() == '[-inf, inf] m'
    assert spec(unit='', min=0.0, max=1.0).bounds_text() == '[0, 1]'


def test_text_and_choice_fields():
    text = spec(text=True, default='')
    assert text.check('a, b') == 'a, b'
    with pytest.raises(ParameterError, match=r'^width = 1.5 must be a string$'):
        text.check(1.5)
    choice = spec(choices=('reject', 'clamp'), default='reject')
    assert choice.check('clamp') == 'clamp'
    with pytest.raises(ParameterError, match=r"^width = 'drop' is not one of reject, clamp$"):
        choice.check('drop')


def test_stops_message_names_both_lifts_in_metres():
    with pytest.raises(ParameterError, match=r'^lift_max = 0.001 m must exceed '
                                             r'lift_min = 0.002 m$'):
        ValveParams(lift_min=2e-3, lift_max=1e-3)
    assert ValveParams(lift_min=1e-3, lift_max=1.0001e-3).stroke == pytest.approx(1e-7)


def test_perimeter_and_stroke_are_their_formulas():
    params = ValveParams(flow_area_factor=2.0, valve_diameter=0.01, lift_min=-1e-3,
                         lift_max=2e-3)
    assert params.perimeter == pytest.approx(2.0 * math.pi * 0.01, rel=1e-15)
    assert params.stroke == pytest.approx(3e-3, rel=1e-15)


def test_parse_value_types_and_messages():
    from valve_twin.core.params import parse_value
    from valve_twin.core.run_config import SimConfig
    assert parse_value('mass', ' 0.5 ') == 0.5
    assert parse_value('discharge_law', 'tanh') == 'tanh'
    assert parse_value('bad_command', 'clamp', SimConfig) == 'clamp'
    with pytest.raises(ParameterError, match=r"^mass = 'x' is not a number \(unit kg\)$"):
        parse_value('mass', 'x')
    with pytest.raises(ParameterError, match=r'not a number \(unit none\)$'):
        parse_value('cd_valve_max', 'x')
    with pytest.raises(ParameterError, match=r"^unknown parameter 'weight'; known: mass, "):
        parse_value('weight', '1')
    assert parse_assignments([' mass = 0.5 ']) == {'mass': 0.5}
    assert parse_assignments(None) == {}
    assert parse_assignments(['discharge_law=a=b']) == {'discharge_law': 'a=b'}
    with pytest.raises(ParameterError, match=r"^expected name=value, got '=1'$"):
        parse_assignments(['=1'])


def test_replace_validates_and_names_every_unknown_field():
    assert ValveParams().replace(mass=0.5).mass == 0.5
    with pytest.raises(ParameterError, match=r'^unknown parameter\(s\): a, b$'):
        ValveParams().replace(b=1.0, a=2.0)
    with pytest.raises(ParameterError, match='mass'):
        ValveParams().replace(mass=-1.0)


def test_describe_entries_hold_the_field_metadata():
    table = describe(ValveParams())
    mass = table['mass']
    assert mass == {'value': 6.8768e-4, 'unit': 'kg', 'min': 0.0, 'max': 10.0,
                    'min_open': True, 'source': 'paper, App. A, Tab. A-1', 'symbol': 'm',
                    'doc': 'poppet mass', 'default': 6.8768e-4}
    assert table['discharge_law']['choices'] == ['constant', 'tanh']
    assert 'choices' not in table['damping']
