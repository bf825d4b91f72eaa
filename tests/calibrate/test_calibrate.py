"""`valve-twin calibrate` on synthetic rigs: true values recovered within the intervals, a
parameter the data cannot see reported as not identifiable, the outputs readable, bad
input refused before anything is computed."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from valve_twin.calibrate.rig_files import write_rig_table
from valve_twin.calibrate.synthetic_rig import HEAVY_POPPET, Sensor, make_rig
from valve_twin.core.flow_input import table_flow
from valve_twin.core.params import LPM, ValveParams
from valve_twin.io.param_files import read_overrides

START = ValveParams().replace(mass=HEAVY_POPPET)
TRUE = {'pretension': 0.40, 'spring_stiffness': 225.0, 'bleed_area': 3.1e-6}
PROFILE_LPM = ((0.0, 0.0), (0.010, 5.0), (0.040, 5.0), (0.040001, 20.0), (0.090, 20.0),
               (0.150, 300.0), (0.180, 300.0), (0.180001, 2.0), (0.250, 2.0))
"""The default rig profile's parts without chatter, shorter: a hold at 5 L/min, a step to
20, a ramp to 300, a step down to 2."""


def _cli(*args, timeout=600):
    return subprocess.run([sys.executable, '-m', 'valve_twin.cli', 'calibrate', *args],
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope='module')
def calibrated(tmp_path_factory):
    """A rig of the heavy poppet with three parameters moved 8-15 % from the start (the
    pressure at 10 kHz with 1 % noise, the flow measured to 0.02 % of its range),
    calibrated by the command with those three and one the model does not use."""
    root = tmp_path_factory.mktemp('calibrate')
    t, q = zip(*PROFILE_LPM, strict=True)
    rig = make_rig(START.replace(**TRUE), flow_spec=table_flow(t, np.asarray(q) * LPM),
                   duration=0.25, seed=7,
                   sensors={'p': Sensor(10_000.0, 5_000.0, noise=0.01, offset=2_000.0,
                                        drift=1_000.0),
                            'q': Sensor(1_000.0, noise=0.0002)})
    table = write_rig_table(rig.rig_data(), root / 'rig.csv')
    out = root / 'out'
    fit = ','.join([*TRUE, 'critical_flow_number'])
    done = _cli(str(table), '--fit', fit, '--out', str(out), '--set', f'mass={HEAVY_POPPET}',
                '--p-bandwidth', '5000', '--x-bandwidth', '10000')
    assert done.returncode == 0, done.stderr
    return out, json.loads((out / 'summary.json').read_text()), done


def test_true_values_lie_within_four_stated_stds_and_closer_than_the_start(calibrated):
    _, summary, _ = calibrated
    for name, truth in TRUE.items():
        entry = summary['parameters'][name]
        assert entry['identifiable'], name
        lo, hi = entry['interval_95']
        assert lo < entry['value'] < hi
        error = math.log(entry['value'] / truth)
        assert abs(error) <= 4.0 * entry['relative_std'], (name, entry['value'], truth)
        start = getattr(START, name)
        assert abs(math.log(entry['value'] / truth)) < 0.5 * abs(math.log(start / truth))


def test_a_parameter_the_model_does_not_use_is_not_identifiable(calibrated):
    _, summary, _ = calibrated
    entry = summary['parameters']['critical_flow_number']   # the constant law ignores it
    assert entry['identifiable'] is False
    assert entry['value'] is None and entry['interval_95'] is None
    assert 'not identifiable' in entry['note']


def test_the_params_file_loads_and_holds_only_what_was_identified(calibrated):
    out, summary, done = calibrated
    overrides = read_overrides(out / 'params.yaml')
    assert 'critical_flow_number' not in overrides
    for name in TRUE:
        assert overrides[name] == pytest.approx(summary['parameters'][name]['value'])
    assert START.replace(**overrides).mass == HEAVY_POPPET
    for name in summary['outputs']:
        assert (out / name).stat().st_size > 0
    assert 'not identifiable' in done.stdout and 'calibrate: layout: 2 flow step(s)' \
        in done.stderr
    assert (out / 'calibration.rrd').read_bytes()[:4] == b'RRF2'
    misfit = summary['fit']['residual_std_over_noise']
    assert set(misfit) == {'p', 'x'} and all(0.8 < v < 2.0 for v in misfit.values())
    assert 'residual std / noise std: pressure' in done.stdout


def test_the_report_says_which_part_of_the_recording_informed_each_parameter(calibrated):
    _, summary, _ = calibrated
    for name in TRUE:
        shares = summary['parameters'][name]['informed_by']
        assert sum(shares.values()) == pytest.approx(1.0)
        assert set(shares) <= {'start', 'step', 'after chatter'}


def test_a_non_empty_out_directory_is_refused(tmp_path):
    (tmp_path / 'rig.csv').write_text('t,q,p\n0,0,0\n')
    (tmp_path / 'out').mkdir()
    (tmp_path / 'out' / 'keep.txt').write_text('mine')
    done = _cli(str(tmp_path / 'rig.csv'), '--out', str(tmp_path / 'out'), timeout=60)
    assert done.returncode == 2 and 'not an empty directory' in done.stderr
