"""`valve-twin track`: a rig recording against the calibrated twin, as text, JSON and
files."""

from __future__ import annotations

import json
import subprocess
import sys

from conftest import REPO
from valve_twin.calibrate.rig_files import write_rig_table
from valve_twin.calibrate.synthetic_rig import make_rig


def test_track_of_the_true_valve_reports_no_mismatch(tmp_path):
    write_rig_table(make_rig(seed=4).rig_data(), tmp_path / 'rig.csv')
    (tmp_path / 'heavy.yaml').write_text('/**:\n  ros__parameters:\n    mass: 0.0205\n')
    cmd = [sys.executable, '-m', 'valve_twin.cli', 'track', 'rig.csv', '--params',
           'heavy.yaml']
    proc = subprocess.run([*cmd, '--json', '--out', 'out'], cwd=tmp_path, capture_output=True,
                          text=True, timeout=300, env={'PYTHONPATH': str(REPO), 'PATH': ''})
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout)
    assert info['alarm_time_s'] is None and info['alarm_now'] is False
    assert info['windows_by_status']['compared'] >= 15
    assert info['samples_counted']['received'] == 8001
    lines = (tmp_path / 'out' / 'windows.csv').read_text().splitlines()
    assert lines[1].startswith('t0_s,t1_s,status,r_mean') and len(lines) == 2 + info['windows']
    assert json.loads((tmp_path / 'out' / 'summary.json').read_text()) == info
    text = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=300,
                          env={'PYTHONPATH': str(REPO), 'PATH': ''}).stdout
    assert 'compared' in text and text.rstrip().endswith('no mismatch')
