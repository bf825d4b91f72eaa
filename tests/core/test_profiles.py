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
