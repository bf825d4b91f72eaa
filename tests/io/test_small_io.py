"""The small pure I/O helpers: JSON-ready values, trajectory tables, telemetry counting."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from valve_twin.integrate.trajectory import SolverStats, Trajectory
from valve_twin.io.json_values import jsonable
from valve_twin.io.tables import COLUMNS, read_trajectory_columns, write_trajectory
from valve_twin.io.telemetry import TelemetryCounter, latencies


def test_jsonable_converts_numpy_and_non_finite_values_recursively():
    value = {1: (np.float64(0.5), np.int64(3), np.bool_(True)),
             'a': [float('nan'), np.float32(np.inf), -math.inf, 2.5, 'x', None]}
    out = jsonable(value)
    assert out == {'1': [0.5, 3, True], 'a': [None, None, None, 2.5, 'x', None]}
    assert type(out['1'][0]) is float and type(out['1'][1]) is int
    assert type(out['1'][2]) is bool
    json.dumps(out, allow_nan=False)                     # no NaN left
    assert jsonable(7) == 7 and jsonable('s') == 's'


def trajectory(n=5):
    t = np.linspace(0.0, 1e-3, n)
    y = np.column_stack([1e-4 * t, 2.0 + t, 1e5 * (1 + t)])
    return Trajectory(t=t, y=y, q=np.full(n, 1.0 / 60000), stats=SolverStats(),
                      solver='test')


@pytest.mark.parametrize('suffix', ['.csv', '.parquet'])
def test_a_trajectory_round_trips_with_unit_columns(tmp_path, suffix):
    traj = trajectory()
    path = write_trajectory(traj, tmp_path / 'a' / 'b' / f'run{suffix}', {'rtol': 1e-6})
    assert path == tmp_path / 'a' / 'b' / f'run{suffix}' and path.exists()
    cols = read_trajectory_columns(path)
    assert tuple(cols) == COLUMNS == ('t_s', 'x_m', 'v_m_s', 'p_pa', 'q_m3_s')
    for name, want in zip(COLUMNS, (traj.t, traj.x, traj.v, traj.p, traj.q), strict=True):
        np.testing.assert_array_equal(cols[name], want)   # %.17g: exact


def test_parquet_keeps_the_metadata_and_other_suffixes_are_refused(tmp_path):
    import pyarrow.parquet as pq
    path = write_trajectory(trajectory(), tmp_path / 'run.parquet', {'solver': 'rodas4'})
    meta = pq.read_schema(path).metadata
    assert json.loads(meta[b'valve_twin']) == {'solver': 'rodas4'}
    assert (tmp_path / 'run.csv').exists() is False
    with pytest.raises(ValueError, match=r"unsupported output format '.txt': use .parquet "
                                         r"or .csv"):
        write_trajectory(trajectory(), tmp_path / 'run.txt', {})


def block(t):
    out = np.zeros((len(t), 5))
    out[:, 0] = t
    return out


def test_telemetry_counter_counts_samples_gaps_and_losses():
    counter = TelemetryCounter(rate_hz=1000.0)
    assert counter.expected == 0 and counter.lost == 0
    counter.add(np.zeros((0, 5)))                        # an empty block: nothing
    assert counter.blocks == 0
    counter.add(block([0.0, 0.001, 0.002]), received_at=5.0)
    assert (counter.received, counter.blocks, counter.gaps) == (3, 1, 0)
    counter.add(block([0.003, 0.004]))                   # continues: no gap
    assert counter.gaps == 0 and counter.arrivals == [(0.002, 5.0)]
    counter.add(block([0.007, 0.008]), received_at=6.0)  # two samples lost
    assert counter.gaps == 1
    assert (counter.t_first, counter.t_last) == (0.0, 0.008)
    assert counter.expected == 9 and counter.received == 7 and counter.lost == 2
    counter.add(block([0.0085]))                         # half a period: a gap too
    assert counter.gaps == 2 and counter.blocks == 4


def test_latencies_against_the_wall_clock_lock():
    arrivals = [(0.5, 10.6), (1.0, 11.2), (2.0, 12.0)]
    # due at wall0 + (t - sim0) / rtf = 10 + (t - 0.5) / 0.5
    np.testing.assert_allclose(latencies(arrivals, 10.0, 0.5, 0.5), [0.6, 0.2, -1.0])
    np.testing.assert_allclose(latencies(arrivals, 10.0, 1.0, 1.0), [1.2, 1.0])
    assert latencies(arrivals, 10.0, 0.0, 0.0).size == 0       # as fast as possible
    assert latencies([], 10.0, 0.0, 1.0).size == 0


def test_the_csv_has_a_plain_header_and_shortest_exact_numbers(tmp_path):
    t = np.array([0.0, 0.5])
    traj = Trajectory(t=t, y=np.array([[1e-4, 0.0, 1e5], [2e-4, -1.5, 2.5e5]]),
                      q=np.array([1.0 / 60000, 0.0]), stats=SolverStats(), solver='test')
    lines = write_trajectory(traj, tmp_path / 'run.csv', {}).read_text().splitlines()
    assert lines == ['t_s,x_m,v_m_s,p_pa,q_m3_s',
                     '0,0.0001,0,100000,1.6666666666666667e-05',
                     '0.5,0.00020000000000000001,-1.5,250000,0']
