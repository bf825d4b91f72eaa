"""The opening delay by the paper's criterion (lift and pressure settled), small grids."""

from __future__ import annotations

import math

import pytest

from valve_twin.studies.opening_criterion import (opening_times, predicted_slope,
                                                  pressure_time_constant, shape_scores)


def test_tau_is_the_linearised_relaxation_time_on_the_stop():
    from valve_twin.core.model import lpm_to_si
    from valve_twin.core.params import ValveParams
    params = ValveParams()
    q = lpm_to_si(500.0)
    area = 0.6 * params.perimeter * 1.7e-3 + 0.6 * 2.7e-6
    assert pressure_time_constant(params, q) == pytest.approx(
        830 * 7.6e-10 * 1e-4 * q / area ** 2, rel=1e-12)
    assert 9e-6 < pressure_time_constant(params, q) < 1.1e-5      # ~10 us at the default S


def test_at_the_literal_perimeter_the_pressure_makes_the_delay_grow_with_flow():
    low, high = (opening_times(0.0301, q, duration=0.02) for q in (300.0, 1000.0))
    for row in (low, high):
        assert row['on_stop'] and row['settled_at_end']
        assert row['t_lift'] < 1e-3                   # the lift alone settles in < 1 ms
    slope = (high['t_settled'] - low['t_settled']) / 700.0
    assert slope == pytest.approx(predicted_slope(0.0301), rel=0.3)    # tau ln(100)
    assert high['t_settled'] > 3 * high['t_lift']


def test_at_the_default_perimeter_the_pressure_adds_little():
    row = opening_times(0.2258, 1000.0, duration=0.02)
    assert row['on_stop']
    assert 0 <= row['t_settled'] - row['t_lift'] < 2e-4
    assert row['t_settled_fine'] >= row['t_settled']
    assert row['t_settled'] < 1e-3


def test_shape_scores_find_a_flat_range_and_a_straight_rise():
    rows = [{'q_lpm': q, 't': 1e-3 if q < 250 else 1e-3 + 4e-6 * (q - 200)}
            for q in (60, 100, 150, 190, 250, 500, 750, 1000)]
    s = shape_scores(rows, 't')
    assert s['flat_spread'] == pytest.approx(1.0)
    assert s['slope_s_per_lpm'] == pytest.approx(4e-6) and s['r2'] == pytest.approx(1.0)
    assert s['ratio_top_to_190'] == pytest.approx(4.2)
    assert math.isfinite(predicted_slope(0.2258)) and predicted_slope(0.2258) > 0


@pytest.mark.parametrize('name', ['opening-criterion', 'damping-heavy', 'discharge-chaos',
                                  'perimeter-holdout'])
def test_the_study_is_registered_with_run_study(name):
    import importlib

    from valve_twin.cli.study_cmd import STUDIES
    assert callable(importlib.import_module(STUDIES[name]).run_study)


def test_the_quick_study_runs_from_the_cli_and_writes_its_files(tmp_path):
    import json

    from conftest import run_cli
    out = json.loads(run_cli('study', 'opening-criterion', '--quick', '--out', str(tmp_path),
                             '--json').stdout)
    assert len(out['rows']) == 6 and out['tolerances']['pressure_of_final'] == 0.01
    for name in ('paper_diff_opening.png', 'opening_criterion.parquet', 'summary.json'):
        assert (tmp_path / name).stat().st_size > 500
