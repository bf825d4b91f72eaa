"""Study bifurcation: the Hopf curve over a simulated stability map (reduced form through
the CLI), and the comparison's bookkeeping on made-up cells."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pyarrow.parquet as pq

from conftest import REPO


def test_the_reduced_study_draws_the_hopf_curve_where_the_runs_change_class(tmp_path):
    proc = subprocess.run([sys.executable, '-m', 'valve_twin.cli', 'study', 'bifurcation',
                           '--quick', '--workers', '2', '--out', str(tmp_path), '--json'],
                          capture_output=True, text=True, timeout=240, cwd=REPO,
                          env=dict(os.environ))
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout)
    assert out['parameter'] == 'pretension' and out['size'] == [12, 10]
    assert out['failed'] == 0 and out['cells_total'] == 120
    for name in ('bifurcation.png', 'cells.parquet', 'hopf_curve.parquet',
                 'regime_changes.parquet', 'summary.json'):
        assert (tmp_path / name).stat().st_size > 1000, name
    cells = pq.read_table(tmp_path / 'cells.parquet').to_pylist()
    assert len(cells) == 120 and {c['pretension'] for c in cells} == set(out['values'])
    # one stabilising Hopf point per pretension, rising with it (docs/stability.md's table)
    curve = pq.read_table(tmp_path / 'hopf_curve.parquet').to_pylist()
    assert [c['pretension'] for c in curve] == out['values']
    assert all(c['direction'] == 'stabilising' for c in curve)
    q_h = [c['q_lpm'] for c in curve]
    assert q_h == sorted(q_h)
    assert abs(q_h[0] - 1.339) < 2e-3 and abs(q_h[-1] - 189.557) < 2e-3    # 2 N, 90 N
    # away from the Hopf curve and the lift-off the runs from rest do what the
    # eigenvalues say: settle on the stable side, oscillate on the unstable side
    away = out['agreement']['away']
    assert away['stable_side'] >= 30 and away['unstable_side'] >= 20
    assert away['stable_share'] >= 0.95 and away['unstable_share'] >= 0.95
    assert out['agreement']['all']['share'] >= 0.85
    assert set(out['agreement']['by_reason']) <= {'near_hopf', 'near_lift_off'}
    assert json.loads((tmp_path / 'summary.json').read_text())['agreement'] == out['agreement']


def test_a_disagreement_is_named_by_where_it_lies():
    from valve_twin.studies.bifurcation import agreement, classify
    flows = [1.0, 10.0, 100.0, 1000.0]                   # one decade per flow step
    found = {'hopf': [{'pretension': 30.0, 'q_lpm': 100.0, 'value_index': 0}],
             'regimes': [{'pretension': 30.0, 'q_lpm': 3.0, 'before': 'seat',
                          'after': 'open'}]}

    def row(cls, stable, amplitude=0.0):
        return {'status': 'ok', 'class': cls, 'amplitude': amplitude,
                'equilibrium': {'stable': stable}}
    rows = [row('unstable', True),                 # 1 L/min: 0.48 step from the lift-off
            row('stable', False, 5e-3),            # 10 L/min: 0.52 step from the lift-off
            row('unstable', True),                 # 100: on the Hopf curve
            row('unstable', True)]                 # 1000: 1 step from it (near)
    cells = classify(rows, 'pretension', [30.0], flows, 'geometric', found, 'linear')
    assert [c['reason'] for c in cells] == ['near_lift_off', 'near_lift_off', 'near_hopf',
                                            'near_hopf']
    far = [1.0, 100.0, 1e4, 1e6]           # two decades per step, 4 to 1 from the curve
    found['hopf'][0]['q_lpm'] = 1e8
    found['regimes'][0]['q_lpm'] = 1e8
    cells = classify([row('unstable', True), row('stable', False, 5e-3),
                      row('stable', False, 0.0), row('stable', True)], 'pretension', [30.0],
                     far, 'geometric', found, 'linear')
    assert [c['reason'] for c in cells[:3]] == ['bistable', 'below_threshold', 'other']
    share = agreement(cells)
    assert share['all']['stable_share'] == 0.5 and share['all']['unstable_share'] == 0.0
    assert share['by_reason'] == {'bistable': 1, 'below_threshold': 1, 'other': 1}
