"""Study stability-maps in its reduced form: 32 cells, the files, the paper's classes."""

from __future__ import annotations

import json

from conftest import run_cli


def test_the_reduced_study_compares_all_32_cells_and_writes_its_files(tmp_path):
    out = json.loads(run_cli('study', 'stability-maps', '--quick', '--workers', '2',
                             '--out', str(tmp_path), '--json').stdout)
    cells = out['cells']
    assert out['failed'] == 0 and len(cells) == 32 and {c['table'] for c in cells} == {1, 2}
    assert sum(c['paper_class'] == 'unstable' for c in cells) == 17      # the paper's count
    assert all(c['class'] in ('stable', 'unstable') for c in cells)
    assert out['agree'] == sum(c['class'] == c['paper_class'] for c in cells)
    by_name = {c['name']: c for c in cells}
    assert by_name['T2_F030_Q50']['class'] == 'unstable'                 # 2.15 kHz chatter
    assert 2000 < by_name['T2_F030_Q50']['dominant_hz'] < 2300
    assert by_name['T1_m0.0005_Q10']['class'] == 'stable'
    for name in ('stability_maps.png', 'cells.parquet', 'summary.json'):
        assert (tmp_path / name).stat().st_size > 1000
    summary = json.loads((tmp_path / 'summary.json').read_text())
    assert summary['agree'] == out['agree'] and len(summary['cells']) == 32
