"""Rig recordings: the sensor model against the clean signal, synthetic rigs written as
tables and bags and read back by read_rig, and bad input refused with the value named."""

from __future__ import annotations

import ast
import json
import math

import numpy as np
import pytest

from conftest import REPO
from valve_twin.calibrate.rig_data import load_mapping, LPM, read_rig, RigData, true_params
from valve_twin.calibrate.rig_files import EPOCH_NS, LATENCY_S, write_rig_bag, write_rig_table
from valve_twin.calibrate.synthetic_rig import (DEFAULT_PROFILE_LPM, make_rig, Sensor,
                                                sim_rate_for)
from valve_twin.errors import ParameterError

DT = 1.0 / 200_000.0          # [s] fine grid of the sensor tests


@pytest.fixture(scope='module')
def rig():
    """The default profile's first 0.12 s (rest, the step to 100 L/min, chatter, the ramp
    down): the heavy poppet, default sensors (flow at 1 kHz, pressure and lift at 20 kHz)."""
    return make_rig(duration=0.12, seed=7)


@pytest.fixture(scope='module')
def bag(rig, tmp_path_factory):
    path = tmp_path_factory.mktemp('rig') / 'bench'
    return write_rig_bag(rig.signals, path, rig.metadata())


# -- the sensor model -------------------------------------------------------------------------

def _ramp(slope: float, n: int = 200_001) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(n) * DT
    return t, slope * t


@pytest.mark.parametrize('order', [1, 2])
def test_filter_delays_a_ramp_by_its_low_frequency_delay(order):
    sensor = Sensor(20_000.0, 2_000.0, order=order)
    t, clean = _ramp(1e6)                                   # 1 MPa/s
    m = sensor.measure(DT, clean, np.random.default_rng(0))
    settled = m['t'] > 20 * sensor.delay_s
    delay = (1e6 * m['t'][settled] - m['measured'][settled]) / 1e6
    assert sensor.delay_s == pytest.approx((1 if order == 1 else math.sqrt(2))
                                           / (2 * math.pi * 2_000.0))
    np.testing.assert_allclose(delay, sensor.delay_s, rtol=1e-6)


@pytest.mark.parametrize('order', [1, 2])
def test_filter_is_minus_3_db_at_its_bandwidth(order):
    sensor = Sensor(50_000.0, 1_000.0, order=order)
    t = np.arange(40_001) * DT
    clean = np.sin(2 * np.pi * 1_000.0 * t)
    out = sensor.filter(DT, clean)
    tail = t > 0.1
    gain = np.sqrt(2 * np.mean(out[tail] ** 2))
    phase = math.atan2(2 * np.mean(out[tail] * np.cos(2 * np.pi * 1e3 * t[tail])),
                       2 * np.mean(out[tail] * np.sin(2 * np.pi * 1e3 * t[tail])))
    assert gain == pytest.approx(1 / math.sqrt(2), rel=1e-3)
    assert phase == pytest.approx(-math.pi / 4 * order, abs=2e-3)


def test_noise_offset_and_drift_are_what_the_sensor_states():
    sensor = Sensor(20_000.0, 5_000.0, noise=0.01, offset=2_000.0, drift=-3_000.0)
    t, clean = _ramp(1e5)                                   # a 1e5 Pa range over 1 s
    m = sensor.measure(DT, clean, np.random.default_rng(1))
    assert m['t'].size == 20_001 and m['t'][1] == pytest.approx(5e-5)
    error = m['measured'] - m['filtered']
    drift, offset = np.polyfit(m['t'], error, 1)
    residual = error - (offset + drift * m['t'])
    assert m['sigma'] == pytest.approx(1_000.0)
    assert offset == pytest.approx(2_000.0, abs=30.0)
    assert drift == pytest.approx(-3_000.0, abs=60.0)
    assert np.std(residual) == pytest.approx(1_000.0, rel=0.03)


def test_sensors_are_validated_and_rates_must_share_a_grid():
    with pytest.raises(ParameterError, match=r'rate_hz = -5 Hz'):
        Sensor(-5)
    with pytest.raises(ParameterError, match=r'order = 3'):
        Sensor(1e4, 1e3, order=3)
    assert sim_rate_for([20_000.0, 1_000.0]) == 200_000.0
    assert sim_rate_for([12_000.0, 7_000.0]) == 252_000.0
    with pytest.raises(ParameterError, match=r'12500.5 Hz'):
        sim_rate_for([12_500.5])


# -- the synthetic rig ------------------------------------------------------------------------

def test_rig_measures_the_valve_with_the_stated_sensors(rig):
    p_sensor = rig.sensors['p']
    t, p = rig.signals['p']
    assert t.size == 2401 and rig.signals['q'][0].size == 121
    assert rig.sim_rate_hz == 200_000.0
    error = p - rig.filtered['p'] - p_sensor.offset - p_sensor.drift * t
    assert rig.sigma['p'] == pytest.approx(1e-3 * np.ptp(rig.clean['p']), rel=0.01)
    assert np.std(error) == pytest.approx(rig.sigma['p'], rel=0.06)
    assert abs(np.mean(error)) < 4 * rig.sigma['p'] / math.sqrt(t.size)
    # the heavy poppet chatters after the step to 100 L/min at 10 ms: stop to stop
    x = rig.clean['x'][(t > 0.012) & (t < 0.08)]
    assert x.max() > 0.99 * rig.params.lift_max and x.min() < 0.05 * rig.params.lift_max
    q = rig.clean['q']
    assert q[rig.signals['q'][0] == pytest.approx(0.05)] == pytest.approx(100 * LPM)
    assert DEFAULT_PROFILE_LPM[2] == (0.010001, 100.0)


def test_a_seed_gives_the_same_rig(rig):
    again = make_rig(duration=0.12, seed=7)
    other = make_rig(duration=0.12, seed=8)
    np.testing.assert_array_equal(again.signals['p'][1], rig.signals['p'][1])
    assert not np.array_equal(other.signals['p'][1], rig.signals['p'][1])
    np.testing.assert_array_equal(other.filtered['p'], rig.filtered['p'])


# -- round trips ----------------------------------------------------------------------------

@pytest.mark.parametrize('suffix', ['.csv', '.parquet'])
def test_tables_round_trip_exactly(rig, tmp_path, suffix):
    data = rig.rig_data()
    back = read_rig(write_rig_table(data, tmp_path / f'rig{suffix}'))
    for name in ('t', 'q', 'p', 'x'):
        np.testing.assert_array_equal(getattr(back, name), getattr(data, name))
    assert back.rates['p'] == pytest.approx(20_000.0)
    assert true_params(back) == json.loads(rig.metadata()['true_params'])
    assert true_params(back)['mass'] == 0.0205
    assert back.notes == ()


def test_a_table_without_x_has_no_lift(rig, tmp_path):
    data = rig.rig_data()
    path = tmp_path / 'rig.csv'
    path.write_text('t,q,p\n' + '\n'.join(f'{a:.17g},{b:.17g},{c:.17g}' for a, b, c in
                                          zip(data.t, data.q, data.p, strict=True)))
    back = read_rig(path)
    assert back.x is None and back.n == data.n


@pytest.mark.parametrize('kind', ['bag', 'mcap'])
def test_recordings_round_trip_on_header_stamps(rig, bag, tmp_path, kind):
    path = bag
    if kind == 'mcap':
        path = write_rig_bag(rig.signals, tmp_path / 'bench.mcap', rig.metadata())
    data = rig.rig_data()
    back = read_rig(path)
    assert back.t_origin_ns == EPOCH_NS          # the stamps, not the log times
    np.testing.assert_allclose(back.t, data.t, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(back.p, data.p)
    np.testing.assert_array_equal(back.x, data.x)
    span = np.ptp(data.q)                         # interpolated at ns-rounded times
    np.testing.assert_allclose(back.q, data.q, rtol=0, atol=1e-12 * span / 1e-6)
    t_q, q = back.series['q']
    np.testing.assert_allclose(t_q, rig.signals['q'][0], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(q, rig.signals['q'][1])
    assert back.rates == pytest.approx({'q': 1_000.0, 'p': 20_000.0, 'x': 20_000.0})
    assert true_params(back)['mass'] == 0.0205 and back.notes == ()
    assert '/rig/pressure 2401' in back.source and LATENCY_S > 0


def test_a_truncated_recording_is_read_and_noted(bag, tmp_path):
    cut = tmp_path / 'cut.mcap'
    whole = (bag / 'bench_0.mcap').read_bytes()
    cut.write_bytes(whole[:int(len(whole) * 0.7)])
    back = read_rig(cut)
    assert 'truncated' in back.notes[0]
    assert 0 < back.duration < 0.12 and back.meta == {}


def test_a_mapping_names_other_columns_topics_and_units(rig, bag, tmp_path):
    data = rig.rig_data()
    path = tmp_path / 'bench.csv'
    rows = np.column_stack([data.t * 1e3, data.q / LPM, data.p / 1e5])
    path.write_text('time_ms,flow_lpm,p_bar\n' + '\n'.join(
        ','.join(repr(float(v)) for v in row) for row in rows))
    mapping = tmp_path / 'mapping.yaml'
    mapping.write_text('t: {column: time_ms, unit: ms}\nq: {column: flow_lpm, unit: L/min}\n'
                       'p: {column: p_bar, unit: bar}\n')
    back = read_rig(path, mapping)
    np.testing.assert_allclose(back.t, data.t, rtol=1e-14, atol=1e-18)
    np.testing.assert_allclose(back.p, data.p, rtol=1e-14, atol=1e-9)
    np.testing.assert_allclose(back.q, data.q, rtol=1e-14, atol=1e-20)
    # in a recording: the log time instead of the stamp, mbar instead of Pa, no lift
    back = read_rig(bag, {'p': {'stamp': 'log', 'unit': 'mbar'}, 'x': None})
    assert back.x is None and back.t_origin_ns == EPOCH_NS
    np.testing.assert_allclose(back.series['p'][0], rig.signals['p'][0] + LATENCY_S,
                               atol=1e-9)
    np.testing.assert_array_equal(back.series['p'][1], rig.signals['p'][1] * 100.0)


# -- bad input ------------------------------------------------------------------------------

def _csv(tmp_path, text, name='bad.csv'):
    path = tmp_path / name
    path.write_text(text)
    return path


def _table(row=None, t=None, p='2e5', q='1e-3', n=100, rate=20_000.0):
    """A CSV of n rows at rate [Hz] with flow q [m^3/s] throughout; the row numbered
    `row` (from 0) at time t [s] with pressure p [Pa]."""
    lines = ['t,q,p'] + [f'{t},{q},{p}' if i == row else f'{i / rate!r},{q},2e5'
                         for i in range(n)]
    return '\n'.join(lines) + '\n'


@pytest.mark.parametrize('text, message', [
    ('', r'is empty \(0 bytes\)'),
    ('t,q,p\n', r'holds no rows \(columns: t, q, p\)'),
    ('t,q\n0,1\n1e-4,2\n', r"no column 'p' for p \(pressure \[Pa\]\); columns: t, q"),
    (_table(50, t=0.0025, p='nan'),
     r'p \(pressure\) has 1 NaN or infinite value\(s\), the first at sample 50: nan Pa'),
    (_table(51, t=0.002),
     r't is not strictly increasing at sample 51: 0.002 s after 0.0025 s'),
    ('t,q,p\n' + '\n'.join(f'{i / 20:.6g},100,2e5' for i in range(50)),
     r'sampled at 20 Hz .*wrong time unit'),
    (_table(q='100'),
     r'q \(flow\) reaches 100 m\^3/s, more than a damper valve can .*wrong unit'),
    ('t,q,p\n0,1e-3,abc\n1e-4,1e-3,def\n', r"column 'p' \(pressure \[Pa\]\) is not numeric"),
])
def test_bad_tables_are_refused_naming_the_value(tmp_path, text, message):
    with pytest.raises(ParameterError, match=message) as info:
        read_rig(_csv(tmp_path, text))
    assert '\n' not in str(info.value)


def test_bad_mappings_and_paths_are_refused(tmp_path, bag):
    with pytest.raises(ParameterError, match=r"p.unit = 'atm' is not a pressure unit; "
                                             r'known: Pa, kPa'):
        load_mapping({'p': {'unit': 'atm'}})
    with pytest.raises(ParameterError, match=r"unknown quantity 'v'"):
        load_mapping({'v': {'unit': 'm/s'}})
    with pytest.raises(ParameterError, match=r'p \(pressure\) cannot be dropped'):
        load_mapping({'p': None})
    with pytest.raises(ParameterError, match=r"x.field = 'position\[a\]' is not a field"):
        load_mapping({'x': {'field': 'position[a]'}})
    with pytest.raises(ParameterError, match=r'does not exist'):
        read_rig(tmp_path / 'none.csv')
    with pytest.raises(ParameterError, match=r"unknown kind '.txt'"):
        read_rig(_csv(tmp_path, 'x', 'rig.txt'))
    with pytest.raises(ParameterError, match=r'/bench/p for p \(pressure \[Pa\]\) is not '
                                             r'recorded; topics: /dyno/flow_rate, /rig/lift'):
        read_rig(bag, {'p': {'topic': '/bench/p'}})
    with pytest.raises(ParameterError, match=r'/dyno/flow_rate \(std_msgs/msg/Float64\) has '
                                             r'no header stamp for q'):
        read_rig(bag, {'q': {'stamp': 'header'}})
    with pytest.raises(ParameterError, match=r'has no number at position\[3\] for x'):
        read_rig(bag, {'x': {'field': 'position[3]'}})
    not_mcap = tmp_path / 'junk.mcap'
    not_mcap.write_bytes(b'not an mcap file at all')
    with pytest.raises(ParameterError, match=r'not an MCAP file'):
        read_rig(not_mcap)
    with pytest.raises(ParameterError, match=r't has 2'):
        RigData(t=[0.0, 1.0], q=[0.0, 0.0, 0.0], p=[0.0, 0.0])


def test_the_calibrate_package_imports_no_ros():
    for path in (REPO / 'valve_twin' / 'calibrate').rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ''] if isinstance(node, ast.ImportFrom) else []
            for name in names:
                assert name.split('.')[0] not in ('rclpy', 'std_msgs', 'sensor_msgs'), path
