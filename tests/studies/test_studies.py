"""Studies fixed-points and opening in their reduced forms: the physics and the files."""

from __future__ import annotations

import json

from conftest import run_cli


def test_fixed_points_study_puts_closed_form_root_and_settled_state_together(tmp_path):
    out = json.loads(run_cli('study', 'fixed-points', '--quick', '--out', str(tmp_path),
                             '--json').stdout)
    flows = {r['q_lpm']: r for r in out['flows']}
    assert sorted(flows) == [2.0, 4.0, 8.0, 14.0, 20.0]
    assert out['max_residual'] < 1e-10                        # f(y_e) = 0
    for row in flows.values():
        assert abs(row['analytic']['x'] - row['equilibrium']['x']) < 1e-9 * 1.7e-3
        assert row['stable'] and not row['on_stop']
    assert flows[2.0]['settled_rel_error']['x'] < 1e-6     # fast focus: settled in 0.1 s
    assert abs(flows[2.0]['equilibrium']['x'] - 5.91e-5) < 1e-7    # physics.md REC value
    for name in ('fixed_points.png', 'fixed_points.parquet', 'summary.json'):
        assert (tmp_path / name).stat().st_size > 1000


def test_opening_study_reaches_the_stop_sooner_at_higher_flow(tmp_path):
    out = json.loads(run_cli('study', 'opening', '--quick', '--workers', '1', '--out',
                             str(tmp_path), '--json').stdout)
    rows = out['rows']
    first = [r['t_first_stop_ms'] for r in rows]
    assert [r['q_lpm'] for r in rows] == [50.0, 500.0, 1000.0]
    assert all(f is not None for f in first) and first[0] > first[1] > first[2] > 0
    assert 3.0 < first[0] < 5.0                   # 3.9 ms at 50 L/min (physics.md)
    for name in ('opening.png', 'opening.parquet', 'summary.json'):
        assert (tmp_path / name).stat().st_size > 500
