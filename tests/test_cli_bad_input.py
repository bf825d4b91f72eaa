"""Every verb refuses bad input the same way: exit status 2, one line on stderr naming the
value, no traceback, and nothing computed or written (it refuses before the work starts).

Each case runs `python -m valve_twin.cli ...` in a folder of its own that holds the files
the mistakes need (a PNG, a text file that is not YAML, a directory, an existing
recording, ...); the folder must be unchanged afterwards. The processes of all cases run
a few at a time when the first case asks for its result, so the file stays fast.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest

from conftest import REPO

PNG = b'\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR' + bytes(64)
FILES = {
    'some.png': PNG,
    'not_params.txt': b'root:x:0:0:root:/root:/bin/bash\ndaemon:x:1:1::/usr/sbin:/bin/sh\n',
    'bad.yaml': b'a: [1\n',
    'empty.yaml': b'',
    'flat.yaml': b'mass: 0.01\n',
    'neg.yaml': b'/**:\n  ros__parameters:\n    mass: -1\n',
    'unknown.yaml': b'/**:\n  ros__parameters:\n    spring: 3\n',
    'badnode.yaml': b'valve_simm:\n  ros__parameters:\n    mass: 0.02\n',
    'wrongnode.yaml': b'valve_dyno:\n  ros__parameters:\n    mass: 0.02\n',
    'csv_profile.yaml': b'valve_dyno:\n  ros__parameters:\n    profile: csv\n',
    'existing.mcap': b'\x89MCAP0\r\n',
    'afile': b'a file\n',
    'split/run_0.mcap': b'\x89MCAP0\r\n',
}
DIRS = ('adir', 'dir.csv', 'dir.png')

# (args, what the one line must contain: the value, and where it helps, the bound)
CASES = [
    # params
    (['params', '--params', 'some.png'], 'some.png: not a ROS params YAML file'),
    (['params', '--params', 'not_params.txt'], 'not_params.txt: not a ROS params YAML'),
    (['params', '--params', 'bad.yaml'], 'bad.yaml: not a ROS params YAML file (invalid'),
    (['params', '--params', 'empty.yaml'], 'empty.yaml: not a ROS params YAML file'),
    (['params', '--params', 'adir'], 'adir'),
    (['params', '--params', 'missing.yaml'], 'missing.yaml'),
    (['params', '--params', ''], "--params '': an empty path"),
    (['params', '--params', 'unknown.yaml'], 'spring'),
    (['params', '--set', 'mass=nan'], 'mass = nan kg'),
    (['params', '--set', 'mass=inf'], 'mass = inf kg'),
    (['params', '--set', 'mass='], "mass = '' is not a number (unit kg)"),
    # fixed-points
    (['fixed-points', '--q', '1e308'], '--q = 1e+308 L/min must lie in [-10000, 10000] L/min'),
    (['fixed-points', '--q=-5e4'], '--q = -50000 L/min'),
    (['fixed-points', '--q', '1,,2'], "--q '1,,2': an empty item"),
    (['fixed-points', '--q', ','], "--q ',': an empty item"),
    (['fixed-points', '--q', 'inf'], '--q = inf L/min'),
    (['fixed-points', '--settle-time', 'nan'], '--settle-time = nan s'),
    (['fixed-points', '--settle-time', '-1'], '--settle-time = -1 s'),
    (['fixed-points', '--settle-time', '1e9'], '1e+09 s at 1000 Hz'),
    (['fixed-points', '--rtol', '0'], '--rtol = 0.0'),
    (['fixed-points', '--params', 'some.png'], '--params some.png'),
    # simulate
    (['simulate', '--duration', '1e9', '--rate', '1e9'],
     '1e+18 output samples, more than the 5e+07'),
    (['simulate', '--plot', 'x.jpgz'], "--plot x.jpgz: format 'jpgz' is unknown; use one of"),
    (['simulate', '--plot', 'noext'], '--plot noext: no format in the name'),
    (['simulate', '--plot', '/dev/null/x.png'], '--plot /dev/null/x.png: cannot write there'),
    (['simulate', '--plot', 'dir.png'], '--plot dir.png: a directory, not a file'),
    (['simulate', '--plot', ''], "--plot '': an empty path"),
    (['simulate', '--out', '/dev/null/x.csv'], '--out /dev/null/x.csv: cannot write there'),
    (['simulate', '--out', 'dir.csv'], '--out dir.csv: a directory, not a file'),
    (['simulate', '--out', 'x.txt'], '--out x.txt: use a .parquet or .csv file'),
    (['simulate', '--out', ''], "--out '': an empty path"),
    (['simulate', '--q', 'nan'], '--q = nan L/min'),
    (['simulate', '--q=-1e308'], '--q = -1e+308 L/min must lie in [-10000, 10000] L/min'),
    (['simulate', '--q', 'abc'], "argument --q: invalid float value: 'abc'"),
    (['simulate', '--rate', '0'], '--rate = 0 Hz'),
    (['simulate', '--rate', 'inf'], '--rate = inf Hz'),
    (['simulate', '--duration', '-1'], '--duration = -1 s'),
    (['simulate', '--rtol', 'nan'], '--rtol = nan'),
    (['simulate', '--sine', '20,8,'], "--sine expects AMP,FREQ[,OFFSET] numbers, got '20,8,'"),
    (['simulate', '--sine', '1e308,8'], '--sine 1e308,8: |AMP| + |OFFSET| = 1e+308 L/min'),
    (['simulate', '--sine', '20,1e308'], '--sine FREQ = 1e+308 Hz'),
    (['simulate', '--rerun', 'save:/dev/null/x.rrd'], '--rerun save:/dev/null/x.rrd'),
    (['simulate', '--rerun', 'bogus'], "unknown Rerun sink 'bogus'"),
    (['simulate', '--overview-hz', 'nan'], '--overview-hz = nan Hz'),
    # indicators
    (['indicators', '--plot', '/dev/null/x'], '--plot /dev/null/x: cannot write there'),
    (['indicators', '--plot', 'afile'], '--plot afile: not a directory'),
    (['indicators', '--q', '1e308'], '--q = 1e+308 L/min'),
    (['indicators', '--duration', '1e9'], '--duration: 1e+09 s at 20000 Hz'),
    (['indicators', '--transient', 'nan'], '--transient = nan s'),
    (['indicators', '--params', 'not_params.txt'], 'not_params.txt'),
    # sweep
    (['sweep', '--spec', 'some.png'], 'sweep spec some.png: not a YAML file'),
    (['sweep', '--spec', 'bad.yaml'], 'sweep spec bad.yaml: not valid YAML'),
    (['sweep', '--spec', 'empty.yaml'], 'sweep spec empty.yaml'),
    (['sweep', '--spec', 'missing.yaml'], 'missing.yaml'),
    (['sweep', '--spec', 'adir'], '--spec adir: a directory, not a file'),
    (['sweep', '--q', '1,,2'], "--q '1,,2': an empty item"),
    (['sweep', '--q', '10', '--out', 'afile'], '--out afile: not a directory'),
    (['sweep', '--q', '10', '--out', '/dev/null/x'], '--out /dev/null/x: cannot write there'),
    (['sweep', '--q', '10', '--grid', 'mass=1,,2'], '--grid mass=1,,2: an empty item'),
    (['sweep', '--q', '10', '--duration', 'nan'], 'duration = nan s'),
    (['sweep', '--q', '10', '--set', 'mass=abc'], "mass = 'abc' is not a number (unit kg)"),
    (['sweep', '--q', '10', '--grid', 'bogus=1,2'], "unknown parameter 'bogus'"),
    (['sweep', '--q', '10', '--scheduler', 'tcp://256.1.1.1:1'], '256.1.1.1 is not an IPv4'),
    (['sweep', '--q', '10', '--scheduler', 'tcp://host'], '--scheduler tcp://host: the port'),
    (['sweep', '--q', '10', '--scheduler', 'tcp://10.1.2.3:8786'], 'not in the clear'),
    (['sweep', '--q', '10', '--scheduler', 'tls://127.0.0.1:8786'], 'give --tls-ca-file'),
    (['sweep', '--q', '10', '--scheduler', 'tls://127.0.0.1:8786', '--tls-ca-file', 'nope.pem',
      '--tls-cert', 'nope.pem', '--tls-key', 'nope.pem'], '--tls-ca-file nope.pem: no such'),
    (['sweep', '--q', '10', '--tls-key', 'k.pem'], 'only with --scheduler tls://'),
    (['study', 'opening', '--quick', '--scheduler', 'tcp://10.1.2.3:8786'], 'not in the clear'),
    (['sweep', '--q', '10', '--workers', '0'], '--workers = 0'),
    (['sweep', '--q', '10', '--workers', '2', '--scheduler', 'tcp://127.0.0.1:8786'],
     '--workers 2: the scheduler tcp://127.0.0.1:8786 has its own workers'),
    # study
    (['study', 'opening', '--quick', '--scheduler', 'tcp://256.1.1.1:1'], '256.1.1.1'),
    (['study', 'chaos', '--quick', '--scheduler', 'tcp://127.0.0.1:8786'],
     '--scheduler: study chaos runs in this process'),
    (['study', 'chaos', '--quick', '--out', 'afile'], '--out afile: not a directory'),
    (['study', 'chaos', '--quick', '--rrd', '/dev/null/x.rrd'], '--rrd /dev/null/x.rrd'),
    (['study', 'mass', '--quick', '--rrd', 'x.txt'], '--rrd x.txt: use a .rrd file'),
    (['study', 'opening', '--quick', '--out', ''], "--out '': an empty path"),
    (['study', 'opening', '--workers', '0'], '--workers = 0'),
    (['study', 'bogus'], "study 'bogus' is not a study"),
    (['study', 'bifurcation', '--param', 'bogus'], '--param bogus: not an axis of study'),
    # info, view, replay
    (['info', 'missing.mcap'], 'missing.mcap'),
    (['info', ''], "recording '': an empty path"),
    (['info', 'some.png'], 'some.png is not an MCAP file'),
    (['view', 'missing.mcap', '--rerun', 'save:x.rrd'], 'recording missing.mcap: no recording'),
    (['view', 'some.png', '--rerun', 'save:x.rrd'], 'recording some.png: not an MCAP file'),
    (['view', 'existing.mcap', '--rerun', 'save:/dev/null/x.rrd'], 'save:/dev/null/x.rrd'),
    (['view', 'existing.mcap', '--rerun', 'none'], '--rerun none would show nothing'),
    (['replay', ''], "recording '': an empty path"),
    (['replay', 'missing.mcap'], 'recording missing.mcap: no recording there'),
    (['replay', 'adir'], 'recording adir: no bag there (a directory without .mcap files)'),
    (['info', 'adir'], 'no recording at adir (a directory without .mcap files)'),
    (['replay', 'some.png'], 'recording some.png: not an MCAP file'),
    (['replay', 'existing.mcap', '--rate', 'nan'], 'rate = nan'),
    (['replay', 'existing.mcap', '--exclude', ','], "--exclude ',': an empty topic name"),
    # record
    (['record', 'existing.mcap'], 'recording existing.mcap: the file exists (never overwritten)'),
    (['record', ''], "recording '': an empty path"),
    (['record', 'adir'], 'recording adir: the bag exists (never overwritten'),
    (['record', 'afile'], 'recording afile: a file of that name exists'),
    (['record', '/dev/null/bag'], 'recording /dev/null/bag: cannot write there'),
    (['record', '/dev/null/x.mcap'], 'recording /dev/null/x.mcap: cannot write there'),
    (['record', 'split/run.mcap', '--split-size', '1e6'], 'split/run_0.mcap'),
    (['record', 'new.mcap', '--topics', '/a,,/b'], "--topics '/a,,/b': an empty topic name"),
    (['record', 'new.mcap', '--split-duration', 'inf'], 'split_duration = inf s'),
    # export
    (['export', 'missing.mcap', '--to', 'x.csv'], 'missing.mcap: no recording there'),
    (['export', 'existing.mcap', '--to', 'x.txt'], '--to x.txt: use a .csv or .parquet or .mcap'),
    (['export', 'existing.mcap', '--to', ''], "--to '': an empty path"),
    (['export', 'existing.mcap', '--to', '/dev/null/x.csv'], 'cannot write there'),
    (['export', 'existing.mcap'], 'the following arguments are required: --to'),
    # calibrate
    (['calibrate', 'missing.csv', '--out', 'o'], 'recording missing.csv: no such file'),
    (['calibrate', 'existing.mcap', '--out', 'o', '--fit', 'bogus'],
     '--fit bogus: not a parameter'),
    (['calibrate', 'existing.mcap', '--out', 'o', '--fit', 'lift_max'],
     '--fit lift_max: cannot be fitted'),
    (['calibrate', 'existing.mcap', '--out', 'o', '--fit', 'mass,mass'],
     '--fit mass is given twice'),
    (['calibrate', 'existing.mcap', '--out', 'o', '--p-bandwidth', 'nan'],
     '--p-bandwidth = nan Hz must be finite'),
    (['calibrate', 'existing.mcap', '--out', 'afile'],
     '--out afile: exists and is not an empty directory'),
    (['calibrate', 'existing.mcap', '--out', 'o'], '/dyno/flow_rate for q (flow [m^3/s]) is '
     'not recorded'),
    # track
    (['track', 'missing.csv'], 'recording missing.csv: no such file'),
    (['track', 'some.png'], 'recording some.png: not an MCAP file'),
    (['track', 'existing.mcap', '--window', 'nan'], '--window = nan s must be finite'),
    (['track', 'existing.mcap', '--learn', '0.01'],
     '--learn = 0.01 s must hold at least two windows (--window = 0.01 s)'),
    (['track', 'existing.mcap', '--params', 'missing.yaml'], '--params missing.yaml: no such'),
    (['track', 'existing.mcap', '--out', 'afile'], '--out afile: not a directory'),
    # up
    (['up', '--params', '/nonexistent.yaml'], '--params /nonexistent.yaml: no such file'),
    (['up', '--set', 'wait_nodes=valve_monitor,9x'], "wait_nodes: '9x': not a node name"),
    (['up', '--params', 'not_params.txt'], '--params not_params.txt: not a ROS params YAML'),
    (['up', '--params', 'flat.yaml'], "flat.yaml: not a ROS params YAML file: 'mass'"),
    (['up', '--params', 'neg.yaml'], 'mass = -1 kg is out of bounds'),
    (['up', '--params', 'badnode.yaml'], "node '/valve_simm' is not in the graph"),
    (['up', '--params', 'wrongnode.yaml'], 'unknown parameter(s) for /valve_dyno: mass'),
    (['up', '--params', 'csv_profile.yaml'], 'profile csv: csv_path is empty'),
    (['up', '--domain-id', '-1'], '--domain-id = -1 must lie in 0..232'),
    (['up', '--domain-id', '233'], '--domain-id = 233 must lie in 0..232'),
    (['up', '--record', ''], "--record '': an empty path"),
    (['up', '--record', 'existing.mcap'], '--record existing.mcap: the file exists'),
    (['up', '--replay', ''], "--replay '': an empty path"),
    (['up', '--replay', 'some.png'], '--replay some.png: not an MCAP file'),
    (['up', '--replay-rate', '2'], '--replay-rate 2: there is no --replay'),
    (['up', '--rerun', 'save:/dev/null/x.rrd'], '--rerun save:/dev/null/x.rrd'),
    (['up', '--profile', 'csv', '--dyno-set', 'csv_path=missing.csv'], 'missing.csv'),
    (['up', '--profile', 'sequence', '--dyno-set', 'levels=1,,2'], "levels = '1,,2'"),
    (['up', '--domain-id', 'abc'], "argument --domain-id: invalid int value: 'abc'"),
]

HEAVY = ('numba', 'dask', 'matplotlib.pyplot', 'rclpy', 'scipy')
PROBE = ('import sys\nfrom valve_twin.cli import main\ntry:\n    rc = main(sys.argv[1:])\n'
         f'finally:\n    print(" ".join(m for m in {HEAVY!r} if m in sys.modules))\n'
         'sys.exit(rc)\n')
# a mistake of each verb but up, whose configuration module imports the compiled model
LIGHT = [
    ['params', '--params', 'some.png'],
    ['fixed-points', '--q', '1e308'],
    ['simulate', '--duration', '1e9', '--rate', '1e9'],
    ['simulate', '--plot', 'x.jpgz'],
    ['indicators', '--plot', '/dev/null/x'],
    ['sweep', '--spec', 'adir'],
    ['sweep', '--q', '10', '--duration', 'nan'],
    ['sweep', '--q', '10', '--scheduler', 'tcp://256.1.1.1:1'],
    ['study', 'opening', '--quick', '--scheduler', 'tcp://256.1.1.1:1'],
    ['info', 'some.png'],
    ['view', 'some.png', '--rerun', 'save:x.rrd'],
    ['replay', 'some.png'],
    ['record', 'existing.mcap'],
    ['track', 'some.png'],
    ['calibrate', 'existing.mcap', '--out', 'o', '--fit', 'bogus'],
]


def _case_id(args: list[str]) -> str:
    return ' '.join(a if a else "''" for a in args)[:70]


def _make_folder(folder: Path) -> None:
    folder.mkdir(parents=True)
    for name, data in FILES.items():
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_bytes(data)
    for name in DIRS:
        (folder / name).mkdir()


def _listing(folder: Path) -> dict[str, bytes | None]:
    return {str(p.relative_to(folder)): (None if p.is_dir() else p.read_bytes())
            for p in sorted(folder.rglob('*'))}


def _run(command: list[str], folder: Path):
    env = {**os.environ, 'PYTHONPATH': os.pathsep.join(
        [str(REPO), *filter(None, [os.environ.get('PYTHONPATH')])])}
    before = _listing(folder)
    proc = subprocess.run(command, capture_output=True, text=True, cwd=folder, env=env,
                          timeout=120)
    return proc, before, _listing(folder)


@pytest.fixture(scope='module')
def results(request, tmp_path_factory):
    """{(kind, case index): (process, listing before, listing after)} of every selected
    case, a few at a time (the cases are independent: each has its own folder)."""
    kinds = {'test_bad_input_is_one_line_exit_2_and_nothing_written': 'cli',
             'test_refused_before_anything_heavy_is_imported': 'light'}
    selected = {(kinds[item.originalname], item.callspec.params['index'])
                for item in request.session.items if item.originalname in kinds}
    root = tmp_path_factory.mktemp('bad_input')
    jobs = {}
    for kind, i in sorted(selected):
        folder = root / f'{kind}{i}'
        _make_folder(folder)
        jobs[(kind, i)] = ([sys.executable, '-m', 'valve_twin.cli', *CASES[i][0]] if
                           kind == 'cli' else [sys.executable, '-c', PROBE, *LIGHT[i]], folder)
    with ThreadPoolExecutor(max_workers=max(2, min(4, os.cpu_count() or 1))) as pool:
        futures = {key: pool.submit(_run, *job) for key, job in jobs.items()}
        out = {key: f.result() for key, f in futures.items()}
    shutil.rmtree(root, ignore_errors=True)
    return out


@pytest.mark.parametrize('index', range(len(CASES)), ids=[_case_id(a) for a, _ in CASES])
def test_bad_input_is_one_line_exit_2_and_nothing_written(results, index):
    args, fragment = CASES[index]
    proc, before, after = results[('cli', index)]
    lines = proc.stderr.splitlines()
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-2000:])
    assert 'Traceback' not in proc.stderr
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith(f'valve-twin {args[0]}: error: '), lines[0]
    assert fragment in lines[0], lines[0]
    assert proc.stdout == ''
    assert after == before, 'the refused command changed its folder'


@pytest.mark.parametrize('index', range(len(LIGHT)), ids=[_case_id(a) for a in LIGHT])
def test_refused_before_anything_heavy_is_imported(results, index):
    proc, _, _ = results[('light', index)]
    assert proc.returncode == 2, proc.stderr
    assert proc.stdout.strip() == '', f'imported before refusing: {proc.stdout.strip()}'


def test_every_verb_has_cases():
    from valve_twin.cli import VERBS
    assert {args[0] for args, _ in CASES} == set(VERBS)
