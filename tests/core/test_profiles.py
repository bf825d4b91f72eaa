"""Flow-rate inputs: every profile kind's value and slope, looping, holding, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from valve_twin.core.flow_input import flow_at, flow_slope
from valve_twin.core.profiles import build_profile, PROFILE_PARAMS
from valve_twin.errors import ParameterError
from valve_twin.io.profile_files import read_csv_profile

PROFILES = {
    'constant': dict(q=1e-3),
    'step': dict(q0=0.0, q1=2e-3, t_step=0.05),
    'ramp': dict(q0=-1e-3, q1=1e-3, t_start=0.1, t_end=0.3),
    'sine': dict(amplitude=1e-3, frequency=8.0, offset=2e-4),
    'chirp': dict(amplitude=1e-3, f0=2.0, f1=30.0, duration=1.0),
    'sequence': dict(levels=[1e-3, -5e-4, 2e-3], dwell=0.1, loop=True),
    'table': dict(times=[0.0, 0.2, 0.5], values=[0.0, 1e-3, -1e-3]),
}


def test_every_kind_is_covered():
    assert set(PROFILES) == set(PROFILE_PARAMS)


@pytest.mark.parametrize('kind', ['constant', 'ramp', 'sine', 'chirp', 'table'])
def test_slope_matches_finite_differences_away_from_corners(kind):
    spec = build_profile(kind, **PROFILES[kind])
    for t in np.linspace(0.013, 1.7, 37):
        h = 1e-7
        numeric = (flow_at(t + h, spec) - flow_at(t - h, spec)) / (2 * h)
        assert flow_slope(t, spec) == pytest.approx(numeric, rel=1e-5, abs=1e-9), (kind, t)


def test_values_of_each_kind():
    at = {k: build_profile(k, **v) for k, v in PROFILES.items()}
    assert flow_at(3.0, at['constant']) == 1e-3
    assert flow_at(0.0499, at['step']) == 0.0 and flow_at(0.0501, at['step']) == 2e-3
    assert flow_at(0.0, at['ramp']) == -1e-3 and flow_at(0.2, at['ramp']) == pytest.approx(0.0)
    assert flow_at(1.0, at['ramp']) == 1e-3
    assert flow_at(1 / 32, at['sine']) == pytest.approx(1.2e-3)        # quarter period at 8 Hz
    assert flow_at(3 / 32, at['sine']) == pytest.approx(-8e-4)         # rebound half-wave
    assert [flow_at(t, at['sequence']) for t in (0.05, 0.15, 0.25, 0.35)] == \
        [1e-3, -5e-4, 2e-3, 1e-3]                                       # loops after 0.3 s
    assert flow_at(0.35, at['table']) == pytest.approx(0.0)


def test_chirp_sweeps_its_frequency_then_holds_it():
    spec = build_profile('chirp', amplitude=1.0, f0=2.0, f1=30.0, duration=1.0)
    t = np.linspace(0, 2, 200001)
    q = np.array([flow_at(s, spec) for s in t])
    crossings = t[1:][np.diff(np.sign(q)) > 0]
    middle = np.sum((crossings > 0.4) & (crossings < 0.6)) / 0.2      # ~ f(0.5 s)
    late = np.sum((crossings > 1.2) & (crossings < 2.0)) / 0.8
    assert middle == pytest.approx(2 + 28 * 0.5, rel=0.08)
    assert late == pytest.approx(30, rel=0.03)


def test_hold_profiles_have_zero_slope_between_jumps():
    for kind in ('step', 'sequence'):
        spec = build_profile(kind, **PROFILES[kind])
        assert all(flow_slope(t, spec) == 0.0 for t in (0.02, 0.07, 0.12, 0.77))


@pytest.mark.parametrize('kind, params, fragment', [
    ('square', {}, 'unknown profile'),
    ('sine', {'amplitude': 1e-3, 'freq': 8}, 'unknown parameter'),
    ('sine', {}, 'missing amplitude'),
    ('sine', {'amplitude': float('nan')}, 'finite'),
    ('sine', {'amplitude': 1e-3, 'frequency': 0.0}, 'positive'),
    ('ramp', {'q1': 1e-3, 't_start': 1.0, 't_end': 0.5}, 't_end'),
    ('table', {'times': [0.0, 0.0], 'values': [1.0, 2.0]}, 'strictly increasing'),
])
def test_bad_profiles_are_refused_clearly(kind, params, fragment):
    with pytest.raises(ParameterError, match=fragment):
        build_profile(kind, **params)


def test_csv_profile_in_litres_per_minute_with_header_and_loop(tmp_path):
    path = tmp_path / 'dyno.csv'
    path.write_text('time_s,flow_lpm\n0.0,0\n0.5,60\n1.0,0\n')
    spec = read_csv_profile(path, loop=True)
    assert flow_at(0.25, spec) == pytest.approx(30 / 60000)
    assert flow_at(1.25, spec) == pytest.approx(30 / 60000)            # looped
    bad = tmp_path / 'bad.csv'
    bad.write_text('0.0\n')
    with pytest.raises(ParameterError, match='time'):
        read_csv_profile(bad)
    with pytest.raises(ParameterError, match='cannot read'):
        read_csv_profile(tmp_path / 'missing.csv')


@pytest.mark.parametrize('kind, params, message', [
    ('square', {}, "unknown profile 'square'; known: constant, step, ramp, sine, chirp, "
                   "sequence, table"),
    ('sine', {'amplitude': 1e-3, 'freq': 8, 'amp': 1}, 'profile sine: unknown parameter(s) '
     'amp, freq; known: amplitude, frequency, offset, phase'),
    ('ramp', {}, 'profile ramp: missing q1, t_end'),
    ('constant', {'q': True}, 'profile constant: q = True must be a finite number'),
    ('constant', {'q': '1'}, "profile constant: q = '1' must be a finite number"),
    ('sine', {'amplitude': 1e-3, 'frequency': -2.0}, 'profile sine: frequency = -2 must be '
     'positive'),
    ('chirp', {'amplitude': 1.0, 'duration': 0.0}, 'profile chirp: duration = 0 must be '
     'positive'),
    ('sequence', {'levels': [1.0], 'dwell': 0.0}, 'profile sequence: dwell = 0 must be '
     'positive'),
    ('ramp', {'q1': 1.0, 't_start': 0.5, 't_end': 0.5}, 'profile ramp: t_end = 0.5 s must '
     'exceed t_start = 0.5 s'),
])
def test_bad_profiles_name_the_profile_the_parameter_and_its_value(kind, params, message):
    with pytest.raises(ParameterError) as info:
        build_profile(kind, **params)
    assert str(info.value) == message


def test_a_value_error_of_the_spec_builder_comes_back_naming_the_profile():
    with pytest.raises(ParameterError, match=r'^profile table: .*strictly increasing'):
        build_profile('table', times=[0.0, 0.0], values=[1.0, 2.0])


def test_step_ramp_and_defaults_at_their_edges():
    step = build_profile('step', q1=2.0, t_step=-0.5)           # a step before t = 0
    assert flow_at(-0.51, step) == 0.0 and flow_at(-0.5, step) == 2.0
    assert flow_at(-10.0, step) == 0.0 and flow_at(10.0, step) == 2.0
    at_zero = build_profile('step', q1=2.0)                      # default t_step = 0
    assert flow_at(-1e-9, at_zero) == 0.0 and flow_at(0.0, at_zero) == 2.0
    ramp = build_profile('ramp', q1=4.0, t_end=2.0)              # from q0 = 0 at t = 0
    assert flow_at(-1.0, ramp) == 0.0 and flow_at(0.5, ramp) == pytest.approx(1.0)
    assert flow_slope(0.5, ramp) == pytest.approx(2.0)
    assert flow_at(3.0, ramp) == 4.0 and flow_slope(3.0, ramp) == 0.0
    assert flow_at(0.7, build_profile('constant')) == 0.0


def test_sine_and_chirp_defaults_and_phase():
    sine = build_profile('sine', amplitude=1.0)                  # 8 Hz, offset 0, phase 0
    assert flow_at(1 / 32, sine) == pytest.approx(1.0)
    assert flow_at(0.0, sine) == pytest.approx(0.0, abs=1e-15)
    shifted = build_profile('sine', amplitude=1.0, frequency=2.0, phase=np.pi / 2,
                            offset=0.5)
    assert flow_at(0.0, shifted) == pytest.approx(1.5)
    chirp = build_profile('chirp', amplitude=2.0, duration=1.0, offset=1.0)   # 1 -> 20 Hz
    assert flow_at(0.0, chirp) == pytest.approx(1.0)
    assert flow_slope(0.0, chirp) == pytest.approx(2.0 * 2 * np.pi * 1.0)
    assert flow_slope(1.5, chirp) == pytest.approx(
        2.0 * 2 * np.pi * 20.0 * np.cos(2 * np.pi * (10.5 + 20.0 * 0.5)))


def test_a_sequence_without_loop_holds_its_last_level():
    seq = build_profile('sequence', levels=[1.0, 2.0, 3.0], dwell=0.1)
    assert [flow_at(t, seq) for t in (0.05, 0.15, 0.25, 0.35, 10.0)] == \
        [1.0, 2.0, 3.0, 3.0, 3.0]
    single = build_profile('sequence', levels=5.0, dwell=1.0, loop=True)   # a bare number
    assert flow_at(7.3, single) == 5.0


def test_a_table_loops_with_its_period_and_holds_when_asked():
    table = build_profile('table', times=[0.0, 1.0], values=[0.0, 1.0], period=2.0)
    assert flow_at(2.5, table) == pytest.approx(0.5)
    assert flow_at(3.5, table) == pytest.approx(1.0)
    held = build_profile('table', times=[0.0, 1.0], values=[0.0, 1.0], hold=1)
    assert flow_at(0.5, held) == 0.0 and flow_at(1.0, held) == 1.0
    assert flow_at(0.5, build_profile('table', times=[0.0, 1.0], values=[0.0, 1.0])) == 0.5


NUMERIC = {kind: [name for name, default in params.items()
                  if name not in ('loop', 'hold', 'times', 'values')]
           for kind, params in PROFILE_PARAMS.items()}


@pytest.mark.parametrize('kind, name', [(k, n) for k, names in NUMERIC.items() for n in names])
def test_every_numeric_parameter_is_checked_under_its_own_name(kind, name):
    bad = [float('nan')] if name == 'levels' else float('nan')
    with pytest.raises(ParameterError) as info:
        build_profile(kind, **{**PROFILES[kind], name: bad})
    message = str(info.value)
    assert message.startswith(f'profile {kind}: {name} = ') and 'nan' in message
    assert message.endswith(' must be a finite number')
