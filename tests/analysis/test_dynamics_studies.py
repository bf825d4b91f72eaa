"""The studies floquet, ramps, basins and exponent-bands in their quick form: they run,
write their files, and their figures of merit say what the full studies measure."""

from __future__ import annotations

import json

import pytest

from valve_twin.cli.study_cmd import STUDIES


@pytest.mark.parametrize('name', ['floquet', 'ramps', 'basins', 'exponent-bands'])
def test_the_study_is_registered_with_run_study(name):
    import importlib
    assert callable(importlib.import_module(STUDIES[name]).run_study)


def _run(name, tmp_path):
    import importlib
    summary = importlib.import_module(STUDIES[name]).run_study(tmp_path, quick=True)
    for path in summary['files']:
        assert (tmp_path / path.split('/')[-1]).stat().st_size > 0
    assert json.loads((tmp_path / 'summary.json').read_text())['study'] == name
    return summary


def test_floquet_study(tmp_path):
    s = _run('floquet', tmp_path)
    (graze,) = s['family_30N']['seat_grazing_lpm']
    assert 35.9 < graze < 36.8                  # 0.5 L/min steps across the grazing
    (hopf,) = s['hopf_cycles']
    assert hopf['mu_1_re'] == pytest.approx(hopf['normal_form_mu_1'], rel=0.02)
    assert hopf['fd_difference'] < 1e-4
    heavy = {(r['mass'], r['crossings_per_period']): r for r in s['heavy_cycles']}
    assert heavy[(0.0305, 1)]['touches_seat'] and heavy[(0.0305, 1)]['mu_1_re'] < 0
    assert heavy[(0.0205, 2)]['frequency_hz'] == pytest.approx(372.0, rel=0.01)


def test_ramps_study(tmp_path):
    s = _run('ramps', tmp_path)
    heavy = [r for r in s['ramps'] if r['case'].startswith('mass')]
    assert len(heavy) == 2
    for row in heavy:
        lo, hi = row['bistable_lpm']
        assert 50.0 < lo < 100.0 and hi > 295.0
    (hopf,) = [r for r in s['ramps'] if r['case'].startswith('pretension')]
    assert 53.59 < hopf['rising_oscillates_lpm'][1] < 56.0


def test_basins_study(tmp_path):
    s = _run('basins', tmp_path)
    by = {(r['grid'], r['mass'], r['q_lpm']): r['chatter_fraction'] for r in s['maps']}
    assert by[('lift x pressure', 0.0305, 100.0)] > 0.0
    assert by[('lift x pressure', 0.0305, 50.0)] == 0.0
    assert by[('lift x velocity', 0.0305, 75.0)] >= 0.5       # the |v0| = 3 m/s rows


def test_exponent_bands_study(tmp_path):
    s = _run('exponent-bands', tmp_path)
    assert s['cases'][0]['agree']
    assert all(b['mean'] - b['half_width'] > 0.0 for b in s['bands'])
