"""Studies fixed-points and opening in their reduced forms: the physics and the files."""

from __future__ import annotations

import json

import pytest

from conftest import run_cli
from valve_twin.core.params import ValveParams


def test_fixed_points_study_puts_closed_form_root_and_settled_state_together(tmp_path):
    out = json.loads(run_cli('study', 'fixed-points', '--quick', '--out', str(tmp_path),
                             '--json').stdout)
    flows = {r['q_lpm']: r for r in out['flows']}
    assert sorted(flows) == [2.0, 4.0, 8.0, 14.0, 20.0]
    assert out['max_residual'] < 1e-10                        # f(y_e) = 0
    for row in flows.values():
        assert abs(row['analytic']['x'] - row['equilibrium']['x']) < 1e-9 * ValveParams.lift_max
        assert row['stable'] and not row['on_stop']
    assert flows[2.0]['settled_rel_error']['x'] < 1e-6     # fast focus: settled in 0.1 s
    assert abs(flows[2.0]['equilibrium']['x'] - 5.91e-5) < 1e-7    # the closed form's value
    for name in ('fixed_points.png', 'fixed_points.parquet', 'summary.json'):
        assert (tmp_path / name).stat().st_size > 1000


def test_opening_study_reaches_the_stop_sooner_at_higher_flow(tmp_path):
    out = json.loads(run_cli('study', 'opening', '--quick', '--workers', '1', '--out',
                             str(tmp_path), '--json').stdout)
    rows = out['rows']
    first = [r['t_first_stop_ms'] for r in rows]
    assert [r['q_lpm'] for r in rows] == [50.0, 500.0, 1000.0]
    assert all(f is not None for f in first) and first[0] > first[1] > first[2] > 0
    assert 3.0 < first[0] < 5.0                   # 3.9 ms at 50 L/min
    for name in ('opening.png', 'opening.parquet', 'summary.json'):
        assert (tmp_path / name).stat().st_size > 500


@pytest.mark.parametrize('name', ['bleed', 'mass', 'pretension', 'stiffness',
                                  'compressibility'])
def test_every_parametric_study_runs_in_its_reduced_form(tmp_path, name):
    from valve_twin.studies.parametric import STUDIES
    out = json.loads(run_cli('study', name, '--quick', '--workers', '1', '--out',
                             str(tmp_path), '--json').stdout)
    assert out['failed'] == 0 and len(out['cases']) == len(STUDIES[name].values) * 4
    for file in ('orbits.png', 'timeseries.png', 'spectra.png', 'map.png', 'cases.parquet',
                 'summary.json'):
        assert (tmp_path / file).stat().st_size > 500


def test_a_parametric_study_writes_orbits_series_spectra_map_and_classes(tmp_path):
    from valve_twin.cli.study_cmd import PARAMETRIC
    from valve_twin.studies.parametric import STUDIES
    assert set(PARAMETRIC) == set(STUDIES)
    rrd = tmp_path / 'damping.rrd'
    out = json.loads(run_cli('study', 'damping', '--quick', '--workers', '1', '--out',
                             str(tmp_path), '--rrd', str(rrd), '--json').stdout)
    from rerun.chunk import RrdReader
    reader = RrdReader(rrd)
    entities = {c.entity_path for c in reader.stream().to_chunks() if not c.is_static}
    assert len(entities) == len(STUDIES['damping'].values) * 4      # one series per curve
    assert len(reader.blueprints()) == 1
    assert out['parameter'] == 'damping' and out['failed'] == 0
    assert len(out['cases']) == len(STUDIES['damping'].values) * 4
    weak = {c['q_lpm']: c for c in out['cases'] if c['value'] == 1.0}
    strong = {c['q_lpm']: c for c in out['cases'] if c['value'] == 400.0}
    # more damping delays the opening (paper Sec. 3C-5)
    assert weak[50.0]['t_first_stop'] is not None
    assert strong[50.0]['t_first_stop'] is None or \
        strong[50.0]['t_first_stop'] > 2 * weak[50.0]['t_first_stop']
    for name in ('orbits.png', 'timeseries.png', 'spectra.png', 'map.png', 'cases.parquet',
                 'summary.json'):
        assert (tmp_path / name).stat().st_size > 500


def test_the_calibration_finds_the_default_perimeter_in_its_zero_objective_range(tmp_path):
    out = json.loads(run_cli('study', 'calibrate', '--quick', '--out', str(tmp_path),
                             '--json').stdout)
    scan = {round(r['perimeter'], 4): r for r in out['scan']}
    assert scan[0.226]['objective'] == 0                     # the calibrated default
    assert scan[0.0301]['mismatches'] >= 1                   # literal perimeter misses Tab. 2
    assert scan[0.35]['outside_band'] >= 1                   # too large: above the band
    assert out['estimate']['range'] == [0.226, 0.226]        # the one zero of the 3
    cells = out['cells_at_default']
    assert len(cells) == 16 and all(c['linear_class'] == c['paper_class'] for c in cells)
    for name in ('calibration.png', 'calibration.parquet', 'summary.json'):
        assert (tmp_path / name).stat().st_size > 500


def test_the_chaos_study_computes_exponents_and_sali_for_both_pretensions(tmp_path):
    out = json.loads(run_cli('study', 'chaos', '--quick', '--out', str(tmp_path),
                             '--json').stdout)
    assert [c['pretension'] for c in out['cases']] == [30.0, 60.0]
    for case in out['cases']:
        assert len(case['exponents']) == 3
        assert abs(sum(case['exponents']) - case['trace_average']) < 1e-3 * abs(
            case['trace_average'])                          # sum = mean divergence
        assert 0 < case['sali_min'] <= case['sali_final'] + 1e-300
    for sub in ('F0_30N', 'F0_60N'):
        for name in ('lyapunov.png', 'sali.png'):
            assert (tmp_path / sub / name).stat().st_size > 500
