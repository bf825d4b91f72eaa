"""Sweeps: the spec, one case's figures, dask on 1 and 2 workers, resume, a real scheduler."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import socket
import subprocess
import time

import pytest

from conftest import REPO, run_cli, VENV_BIN
from valve_twin.core.params import ValveParams
from valve_twin.errors import ParameterError
from valve_twin.studies.case_metrics import run_case
from valve_twin.studies.sweep_engine import evaluate, run_sweep, science
from valve_twin.studies.sweep_spec import Case, load_spec, spec_from_mapping, SweepSpec

SMALL = SweepSpec(grid={'mass': (0.0005, 0.0205)}, flows_lpm=(10.0, 500.0), duration=0.02)


def test_a_yaml_spec_expands_to_every_combination_and_bad_specs_are_clear(tmp_path):
    path = tmp_path / 'spec.yaml'
    path.write_text('duration: 0.1\nflows_lpm: [10, 50, 100]\nbase: {damping: 12}\n'
                    'grid:\n  mass: [0.0005, 0.0105]\n  pretension: [0.35, 30, 60]\n')
    spec = load_spec(path)
    cases = spec.cases()
    assert len(cases) == 2 * 3 * 3 and all(c.duration == 0.1 for c in cases)
    assert cases[0].overrides == {'damping': 12.0, 'mass': 0.0005, 'pretension': 0.35}
    assert len({c.key('v') for c in cases}) == len(cases)           # distinct keys
    assert cases[0].key('v') != cases[0].key('w')                     # code enters the key
    for bad, words in (({'grid': {'mas': [1]}, 'flows_lpm': [1]}, 'mas'),
                       ({'grid': {'mass': [-1.0]}, 'flows_lpm': [1]}, 'mass'),
                       ({'grid': {}, 'flows_lpm': []}, 'flow'),
                       ({'grids': {}}, 'unknown keys')):
        with pytest.raises(ParameterError, match=words):
            spec_from_mapping(bad)
    path.write_text('grid: [unclosed')
    with pytest.raises(ParameterError, match='YAML'):
        load_spec(path)


def test_a_case_classes_a_settling_and_a_chattering_valve():
    settled = run_case({}, 10.0, duration=0.05)
    assert settled['class'] == 'stable' and settled['motion'] == 'steady'
    assert 0 < settled['settling_time_s'] < 0.05
    assert settled['equilibrium']['stable'] and settled['equilibrium']['on_stop'] is None
    assert abs(settled['final']['x'] - settled['equilibrium']['x']) < 1e-3 * ValveParams.lift_max
    chatter = run_case({'pretension': 30.0}, 50.0, duration=0.05)     # ~2.15 kHz
    assert chatter['class'] == 'unstable' and chatter['motion'] == 'periodic'
    assert 2000 < chatter['dominant_hz'] < 2300 and chatter['amplitude'] > 0.01


def test_a_failing_case_is_recorded_and_the_sweep_goes_on(tmp_path):
    from valve_twin.studies.sweep_spec import code_version
    bad = Case({'mass': -1.0}, 10.0, 0.01, 1e-6)       # past the spec's checks
    row = evaluate(vars(bad))
    assert row['status'] == 'error' and row['transient'] is False   # it would fail again
    assert row['code'] == code_version()
    good = SMALL.cases()[:1]
    cache = tmp_path / 'cache'
    cache.mkdir()
    (cache / f'{good[0].key(code_version())}.json').write_text('null')   # not a result
    (cache / 'x.tmp123').write_text('{')                 # a crash between write and rename
    result = run_sweep([bad, *good], cache, workers=1, progress=False)
    assert result.failed == 1 and 'mass' in result.rows[0]['error']
    assert result.rows[1]['status'] == 'ok' and result.computed == 2
    assert not list(cache.glob('*.tmp*'))


def test_one_and_two_workers_give_identical_results_and_the_cache_is_reused(tmp_path):
    one = run_sweep(SMALL.cases(), tmp_path / 'a', workers=1, progress=False)
    two = run_sweep(SMALL.cases(), tmp_path / 'b', workers=2, progress=False)
    assert (one.workers, two.workers) == (1, 2) and one.computed == two.computed == 4
    assert [science(r) for r in one.rows] == [science(r) for r in two.rows]
    again = run_sweep(SMALL.cases(), tmp_path / 'b', workers=2, progress=False)
    assert again.computed == 0 and again.cached == 4 and again.workers == 0
    assert [science(r) for r in again.rows] == [science(r) for r in two.rows]


def _sweep_args(out):
    return ['sweep', '--grid', 'mass=0.0205,0.0305,0.0105', '--q', '500,100',
            '--duration', '0.5', '--workers', '1', '--out', str(out), '--json']


def test_an_interrupted_sweep_resumes_with_the_same_results(tmp_path):
    out = tmp_path / 'run'
    proc = subprocess.Popen([str(VENV_BIN / 'valve-twin'), *_sweep_args(out)], cwd=REPO,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    cache = out / 'cache'
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list(cache.glob('*.json'))) < 1:
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGINT)                 # Ctrl-C in the middle
    proc.wait(timeout=60)
    done_before = len(list(cache.glob('*.json')))
    assert 0 < done_before < 6
    resumed = json.loads(run_cli(*_sweep_args(out)).stdout)
    assert resumed['cached'] == done_before and resumed['computed'] == 6 - done_before
    fresh = json.loads(run_cli(*_sweep_args(tmp_path / 'fresh')).stdout)
    assert [science(r) for r in resumed['cases']] == [science(r) for r in fresh['cases']]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def _stop(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=20)
    except (ProcessLookupError, subprocess.TimeoutExpired):
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def test_a_sweep_runs_through_a_real_scheduler_and_two_worker_processes(tmp_path):
    port = _free_port()
    address = f'tcp://127.0.0.1:{port}'
    dask = str(VENV_BIN / 'dask')
    procs = [subprocess.Popen([dask, 'scheduler', '--host', '127.0.0.1', '--port', str(port),
                               '--no-dashboard'], cwd=REPO, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, start_new_session=True)]
    try:
        for _ in range(2):
            procs.append(subprocess.Popen(
                [dask, 'worker', address, '--nthreads', '1', '--nworkers', '1', '--host',
                 '127.0.0.1', '--no-dashboard'], cwd=REPO, stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL, start_new_session=True))
        from dask.distributed import Client
        with Client(address, timeout='60s') as client:
            client.wait_for_workers(2, timeout=120)
        args = ['sweep', '--grid', 'mass=0.0005,0.0205', '--q', '10,500', '--duration',
                '0.02', '--json']
        out = json.loads(run_cli(*args, '--scheduler', address, '--out',
                                 str(tmp_path / 'remote')).stdout)
        assert out['workers'] == 2 and out['computed'] == 4 and out['failed'] == 0
        assert out['scheduler'] == address
        local = run_sweep(SMALL.cases(), tmp_path / 'local', workers=1, progress=False)
        assert [science(r) for r in out['cases']] == [science(r) for r in local.rows]
    finally:
        for proc in reversed(procs):
            _stop(proc)


def test_a_sweep_reaches_a_tls_scheduler_with_its_certificates_and_not_without(tmp_path):
    """A scheduler and worker that require TLS (temporary certificates, one self-signed
    certificate for all, as dask's own Security.temporary): the sweep with --tls-* runs
    through it; without them it is refused before connecting; a scheduler beyond this
    machine in the clear is refused."""
    pytest.importorskip('cryptography')
    from distributed.security import Security
    temp = Security.temporary()
    pems = {'ca': temp.tls_ca_file, 'cert': temp.tls_client_cert, 'key': temp.tls_client_key}
    files = {}
    for name, text in pems.items():
        files[name] = tmp_path / f'{name}.pem'
        files[name].write_text(text)
    tls = ['--tls-ca-file', str(files['ca']), '--tls-cert', str(files['cert']),
           '--tls-key', str(files['key'])]
    port = _free_port()
    address = f'tls://127.0.0.1:{port}'
    dask = str(VENV_BIN / 'dask')
    procs = [subprocess.Popen([dask, 'scheduler', '--protocol', 'tls', '--host', '127.0.0.1',
                               '--port', str(port), '--no-dashboard', *tls], cwd=REPO,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True)]
    try:
        procs.append(subprocess.Popen(
            [dask, 'worker', address, '--nthreads', '1', '--nworkers', '1', '--host',
             '127.0.0.1', '--no-dashboard', *tls], cwd=REPO, stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL, start_new_session=True))
        from dask.distributed import Client
        security = Security(tls_ca_file=str(files['ca']), tls_client_cert=str(files['cert']),
                            tls_client_key=str(files['key']), require_encryption=True)
        with Client(address, security=security, timeout='60s') as client:
            client.wait_for_workers(1, timeout=120)      # up: it speaks TLS
        args = ['sweep', '--grid', 'mass=0.0005', '--q', '10,500', '--duration', '0.02',
                '--json', '--scheduler', address]
        out = json.loads(run_cli(*args, *tls, '--out', str(tmp_path / 'tls')).stdout)
        assert out['workers'] == 1 and out['computed'] == 2 and out['failed'] == 0
        refused = run_cli(*args, '--out', str(tmp_path / 'no'), check=False)
        assert refused.returncode == 2 and '--tls-ca-file' in refused.stderr
    finally:
        for proc in reversed(procs):
            _stop(proc)
    clear = run_cli('sweep', '--q', '10', '--scheduler', 'tcp://10.1.2.3:8786', check=False)
    assert clear.returncode == 2 and 'not in the clear' in clear.stderr


def test_ranges_expand_to_linear_and_geometric_values_and_bad_ones_are_refused():
    from valve_twin.studies.sweep_spec import expand_values
    assert expand_values('0.0005:0.0305:4', 'm') == pytest.approx((0.0005, 0.0105, 0.0205,
                                                                   0.0305))
    assert expand_values('log:1:100:3', 'q') == pytest.approx((1.0, 10.0, 100.0))
    assert expand_values('10,50', 'q') == (10.0, 50.0) and expand_values(3.0, 'x') == (3.0,)
    spec = spec_from_mapping({'grid': {'mass': '0.0005:0.0305:1000'},
                              'flows_lpm': 'log:1:500:100'})
    assert len(spec.cases()) == 100_000
    assert spec.flows_lpm[0] == pytest.approx(1.0) and spec.flows_lpm[-1] == pytest.approx(500)
    for bad, fragment in (('1:2', 'START:STOP:COUNT'), ('log:0:5:3', 'START and STOP > 0'),
                          ('1:2:0', 'COUNT in'), ('1:2:x', 'whole number'), ('1,,2', 'empty'),
                          ('a', 'not a number')):
        with pytest.raises(ParameterError, match=fragment):
            expand_values(bad, 'grid mass')


def test_cases_go_in_batches_that_keep_every_worker_busy_and_each_case_cached(tmp_path):
    from valve_twin.studies.sweep_engine import batch_size, BATCHES_PER_WORKER, MAX_BATCH
    assert batch_size(10, 2) == 1 and batch_size(10_000, 2) == MAX_BATCH
    assert batch_size(160, 2) == 160 // (BATCHES_PER_WORKER * 2)
    spec = spec_from_mapping({'grid': {'mass': '0.0005:0.0205:3'}, 'flows_lpm': [10, 500],
                              'duration': 0.02, 'equilibria': False})
    result = run_sweep(spec.cases(), tmp_path / 'cache', workers=1, progress=False)
    assert result.computed == 6 and result.failed == 0
    assert all(r['equilibrium'] is None for r in result.rows)
    assert len(list((tmp_path / 'cache').glob('*.json'))) == 6       # one file a case
    again = run_sweep(spec.cases(), tmp_path / 'cache', workers=1, progress=False)
    assert again.cached == 6 and [science(r) for r in again.rows] == \
        [science(r) for r in result.rows]
    with_eq = Case({'mass': 0.0005}, 10.0, 0.02, 1e-6)
    assert with_eq.key('v') != dataclasses.replace(with_eq, equilibria=False).key('v')


def test_a_two_axis_sweep_draws_its_class_map_and_others_are_refused(tmp_path):
    png = tmp_path / 'map.png'
    out = json.loads(run_cli('sweep', '--grid', 'mass=0.0005:0.0205:2', '--q', 'log:10:500:2',
                             '--duration', '0.02', '--workers', '1', '--out',
                             str(tmp_path / 's'), '--plot', str(png), '--json').stdout)
    assert str(png) in out['files'] and png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    from valve_twin.studies.sweep_plot import map_axes
    spec = spec_from_mapping({'grid': {'mass': [0.0005, 0.0205]}, 'flows_lpm': [10, 500]})
    assert map_axes(spec)[0] == 'q_lpm' and map_axes(spec)[2] == 'mass'
    one = run_cli('sweep', '--grid', 'mass=0.0005', '--q', '10', '--plot', str(png),
                  check=False)
    assert one.returncode == 2 and 'two axes' in one.stderr


def test_the_sweep_command_writes_its_files_and_refuses_bad_options(tmp_path):
    out = json.loads(run_cli('sweep', '--grid', 'pretension=30', '--q', '50', '--duration',
                             '0.02', '--workers', '1', '--out', str(tmp_path / 's'),
                             '--json').stdout)
    assert out['cases'][0]['class'] in ('stable', 'transient_chatter', 'unstable')
    assert all(os.path.exists(f) for f in out['files'])
    import pyarrow.parquet as pq
    table = pq.read_table(tmp_path / 's' / 'cases.parquet').to_pydict()
    assert table['param.pretension'] == [30.0] and table['q_lpm'] == [50.0]
    for bad, words in ((['--grid', 'mass=abc', '--q', '1'], "mass = 'abc' is not a number"),
                       (['--grid', 'mass', '--q', '1'], 'NAME=VALUE'),
                       (['--q', '1', '--workers', '0'], 'workers'),
                       (['--q', '1', '--scheduler', 'localhost:1'], 'tcp://')):
        proc = run_cli('sweep', *bad, '--out', str(tmp_path / 'x'), check=False)
        assert proc.returncode == 2 and words in proc.stderr, proc.stderr


def test_indicators_tell_chaotic_from_periodic_chatter(tmp_path):
    out = json.loads(run_cli('sweep', '--grid', 'pretension=30', '--q', '10,50', '--duration',
                             '0.1', '--indicators', '--workers', '2', '--out',
                             str(tmp_path), '--json').stdout)
    motion = {c['q_lpm']: (c['motion'], c['lambda_1_per_cycle']) for c in out['cases']}
    assert motion[10.0][0] == 'chaotic' and motion[10.0][1] > 0.3    # docs/indicators.md
    assert motion[50.0][0] == 'periodic' and abs(motion[50.0][1]) < 0.02
