"""The `valve-twin` command: JSON contracts, outputs written, clear errors without tracebacks."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import REPO, run_cli
from valve_twin.core.params import field_names
from valve_twin.io.tables import read_trajectory_columns


def test_params_json_lists_every_parameter():
    out = json.loads(run_cli('params', '--json', '--set', 'mass=0.0105').stdout)
    assert list(out['params']) == list(field_names())
    mass = out['params']['mass']
    assert mass['value'] == 0.0105 and mass['unit'] == 'kg' and mass['min'] == 0.0
    assert 'App. A' in mass['source']
    assert out['params']['flow_area_factor']['source'].startswith('calibrated')


def test_params_table_is_human_readable():
    text = run_cli('params').stdout
    assert 'pretension' in text and 'N/m' in text and 'perimeter S' in text


@pytest.mark.parametrize('args, fragment', [
    (['params', '--set', 'mass=-3'], 'mass = -3 kg is out of bounds'),
    (['params', '--set', 'spring=3'], "unknown parameter 'spring'"),
    (['params', '--params', 'missing.yaml'], 'cannot read parameter file'),
    (['simulate', '--q', 'nan'], '--q = nan L/min must be finite'),
    (['simulate', '--duration', '-1'], '--duration'),
    (['fixed-points', '--q', '2,x'], '--q expects'),
    (['simulate', '--sine', '20,-8'], '--sine expects'),
])
def test_bad_input_gives_a_clear_error_and_no_traceback(args, fragment):
    proc = run_cli(*args, check=False)
    assert proc.returncode == 2
    assert fragment in proc.stderr
    assert 'Traceback' not in proc.stderr


def test_params_file_overrides_are_applied():
    out = json.loads(run_cli('params', '--json', '--params',
                             str(REPO / 'config' / 'heavy_poppet.yaml')).stdout)
    assert out['params']['mass']['value'] == 0.0205


def test_fixed_points_json_contract():
    out = json.loads(run_cli('fixed-points', '--q', '2,20,100', '--settle-time', '0.3',
                             '--json').stdout)
    rows = out['flows']
    assert [r['q_lpm'] for r in rows] == [2.0, 20.0, 100.0]
    for row in rows:
        assert {'q_lpm', 'analytic', 'settled', 'residual', 'eigenvalues', 'on_stop'} <= set(row)
        assert set(row['analytic']) >= {'x', 'p'} and set(row['settled']) >= {'x', 'v', 'p'}
        assert row['residual'] < 1e-9 and len(row['eigenvalues']) == 3
    assert rows[0]['on_stop'] is False and rows[2]['on_stop'] is True
    assert rows[0]['settled']['x'] == pytest.approx(rows[0]['analytic']['x'], rel=1e-6)


def test_simulate_writes_data_and_plot_and_reports_json(tmp_path):
    data, plot = tmp_path / 'run.parquet', tmp_path / 'run.png'
    out = json.loads(run_cli('simulate', '--q', '50', '--duration', '0.01', '--out',
                             str(data), '--plot', str(plot), '--json').stdout)
    assert {'final', 'max_lift', 't_first_stop', 'steps', 'nfev', 'wall_s', 'rtf',
            'solver'} <= set(out)
    assert out['solver'] == 'rodas4' and out['steps'] > 0 and out['rtf'] > 0
    assert out['t_first_stop'] == pytest.approx(3.9e-3, rel=0.05)
    cols = read_trajectory_columns(data)
    assert list(cols) == ['t_s', 'x_m', 'v_m_s', 'p_pa', 'q_m3_s']
    assert cols['t_s'].size == 201 and cols['x_m'][-1] == pytest.approx(out['final']['x'])
    assert np.max(cols['x_m']) == pytest.approx(out['max_lift'])
    assert plot.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n' and plot.stat().st_size > 20_000


def test_simulate_csv_output_with_the_reference_solver(tmp_path):
    data = tmp_path / 'run.csv'
    out = json.loads(run_cli('simulate', '--q', '8', '--duration', '0.005', '--solver',
                             'scipy-radau', '--out', str(data), '--json').stdout)
    assert out['solver'] == 'scipy-radau'
    cols = read_trajectory_columns(data)
    assert cols['t_s'][-1] == pytest.approx(0.005) and np.isfinite(cols['p_pa']).all()


def test_simulate_dyno_sine_with_rebound(tmp_path):
    data = tmp_path / 'sine.parquet'
    out = json.loads(run_cli('simulate', '--sine', '20,8', '--duration', '0.13', '--rate',
                             '2000', '--out', str(data), '--json').stdout)
    cols = read_trajectory_columns(data)
    assert cols['q_m3_s'].min() < 0 < cols['q_m3_s'].max()
    assert np.isfinite(cols['x_m']).all() and cols['p_pa'].min() < 0
    assert out['max_lift'] > 1e-4


def test_unknown_studies_and_bad_worker_counts_are_clear_errors():
    proc = run_cli('study', 'bogus', check=False)
    assert proc.returncode == 2 and 'not a study' in proc.stderr and 'calibrate' in proc.stderr
    proc = run_cli('study', 'opening', '--workers', '0', check=False)
    assert proc.returncode == 2 and 'workers' in proc.stderr


def test_indicators_json_contract_and_paper_figures(tmp_path):
    proc = run_cli('indicators', '--q', '10', '--set', 'pretension=30', '--duration', '0.2',
                   '--rtol', '1e-7', '--json', '--plot', str(tmp_path))
    out = json.loads(proc.stdout)
    for key in ('exponents', 'sali_final', 'sali_min', 'dominant_hz', 'class'):
        assert key in out, key
    lam = out['exponents']
    assert len(lam) == 3 and lam == sorted(lam, reverse=True)
    assert sum(lam) == pytest.approx(out['trace_average'], rel=1e-4)   # Liouville
    assert out['class'] == 'chaotic' and lam[0] > 1000.0      # docs/indicators.md
    assert 1800.0 <= out['dominant_hz'] <= 2900.0    # irregular, about the 2.1-2.9 kHz band
    for name in ('lyapunov.png', 'sali.png'):
        assert (tmp_path / name).stat().st_size > 10_000


def test_indicators_of_a_settled_valve_are_its_eigenvalues():
    out = json.loads(run_cli('indicators', '--q', '10', '--duration', '0.05', '--json').stdout)
    assert out['class'] == 'fixed_point' and out['exponents_method'] == 'eigenvalues'
    assert out['dominant_hz'] is None and max(out['exponents']) < 0
