"""Rerun views: sinks, the dashboard blueprint, a saved .rrd read back with Rerun's reader."""

from __future__ import annotations

import json
import socket
import time

import numpy as np
import psutil
import pytest

from conftest import run_cli
from valve_twin.core.flow_input import constant_flow
from valve_twin.core.model import LPM, ValveModel
from valve_twin.core.params import ValveParams
from valve_twin.io.log_config import VizConfig
from valve_twin.io.rerun_sinks import parse_sink, SinkError
from valve_twin.io.rerun_views import DashboardLogger, open_stream, SIGNALS

FULL_RATE = VizConfig(sink='none', overview_hz=0.0)


def read_rrd(path, static_bars=None):
    """{entity: (sim times [s], values)} of the timed scalar entities, the static series
    names, the other timed entities' row counts, the number of blueprints; static_bars (a
    dict), if given, gets {entity: [(abscissa, values), ...]} of the static bar charts."""
    from rerun.chunk import RrdReader
    reader = RrdReader(path)
    series: dict[str, list] = {}
    names: dict[str, str] = {}
    rows: dict[str, int] = {}
    for chunk in reader.stream().to_chunks():
        batch = chunk.to_record_batch()
        columns = batch.schema.names
        if chunk.is_static:
            if static_bars is not None and 'BarChart:values' in columns:
                for values, abscissa in zip(batch.column('BarChart:values').to_pylist(),
                                            batch.column('BarChart:abscissa').to_pylist(),
                                            strict=True):
                    static_bars.setdefault(chunk.entity_path, []).append(
                        (_tensor(abscissa[0]), _tensor(values[0])))
            if 'SeriesLines:names' in columns:
                names[chunk.entity_path] = batch.column('SeriesLines:names').to_pylist()[0][0]
            continue
        rows[chunk.entity_path] = rows.get(chunk.entity_path, 0) + chunk.num_rows
        if 'Scalars:scalars' in columns and 'sim_time' in columns:
            t = batch.column('sim_time').cast('int64').to_numpy() * 1e-9
            v = np.array([row[0] for row in batch.column('Scalars:scalars').to_pylist()])
            series.setdefault(chunk.entity_path, []).append((t, v))
    out = {}
    for entity, parts in series.items():
        t = np.concatenate([p[0] for p in parts])
        v = np.concatenate([p[1] for p in parts])
        order = np.argsort(t, kind='stable')
        out[entity] = (t[order], v[order])
    return out, names, rows, len(reader.blueprints())


def _tensor(value) -> np.ndarray:
    """A TensorData cell of a record batch as a flat array."""
    kind, = [k for k, v in value['buffer'].items() if v is not None] if isinstance(
        value['buffer'], dict) else [None]
    data = value['buffer'][kind] if kind else value['buffer']
    return np.asarray(data, dtype=float).ravel()


@pytest.fixture(scope='module')
def chatter_run():
    from valve_twin.integrate.session import simulate_rodas
    model = ValveModel(ValveParams().replace(pretension=30.0))
    return simulate_rodas(model, constant_flow(50 * LPM), 0.12)


def test_sink_forms_and_clear_errors():
    assert parse_sink('none') == ('none', '')
    assert parse_sink('save:run.rrd') == ('save', 'run.rrd')
    assert parse_sink('spawn') == ('spawn', '')
    assert parse_sink('serve') == ('serve', '9876')
    assert parse_sink('serve:9000') == ('serve', '9000')
    assert parse_sink('connect')[1].startswith('rerun+http://127.0.0.1:')
    for bad in ('save:', 'serve:abc', 'serve:70000', 'viewer', 'spawn:x'):
        with pytest.raises(SinkError):
            parse_sink(bad)


def test_a_saved_run_holds_every_sample_with_units_and_the_dashboard(tmp_path, chatter_run):
    traj = chatter_run
    path = tmp_path / 'run.rrd'
    logger = DashboardLogger(open_stream(f'save:{path}'), FULL_RATE)
    logger.trajectory(traj.t, traj.y, traj.q)
    logger.alarm(0.05, True, 'chatter alarm raised: periodic, 2150 Hz')
    logger.figures(0.06, 1.5, 0.3)
    logger.close()
    series, names, rows, blueprints = read_rrd(path)
    assert blueprints == 1
    for s in SIGNALS:
        t, v = series['/' + s.entity]
        assert t.size == traj.t.size                           # every sample, once
        np.testing.assert_allclose(t, traj.t, atol=1e-9)
        column = np.column_stack([traj.t, traj.y, traj.q])[:, s.column]
        np.testing.assert_allclose(v, column * s.scale, rtol=1e-12)
        assert '[' in names['/' + s.entity]                    # the unit in the name
    assert names['/signals/x'] == 'lift x [mm]'
    assert rows['/phase'] >= 2 and rows['/spectrum'] >= 1 and rows['/alarms'] == 1
    assert series['/chaos/lambda_1'][1].tolist() == [1.5]


def test_the_overview_keeps_each_buckets_extremes_and_a_full_rate_recent_window(
        tmp_path, chatter_run):
    traj = chatter_run
    path = tmp_path / 'overview.rrd'
    config = VizConfig(sink='none', overview_hz=1000.0, recent_window=0.01)
    logger = DashboardLogger(open_stream(f'save:{path}'), config)
    logger.trajectory(traj.t, traj.y, traj.q)
    logger.close()
    bars: dict = {}
    series, _, _, blueprints = read_rrd(path, bars)
    assert blueprints == 1
    block = np.column_stack([traj.t, traj.y, traj.q])
    bucket = np.floor(traj.t * 1000.0 + 1e-9)
    for s in SIGNALS:
        t, v = series['/' + s.entity]
        assert t.size <= 2 * np.unique(bucket).size < traj.t.size / 5   # decimated
        assert np.all(np.diff(t) > 0)                                   # in time order
        values = block[:, s.column] * s.scale
        for b in np.unique(bucket):                # each bucket: its own min and max
            inside = bucket == b
            shown = v[np.floor(t * 1000.0 + 1e-9) == b]
            assert shown.min() == pytest.approx(values[inside].min(), rel=1e-12, abs=1e-12)
            assert shown.max() == pytest.approx(values[inside].max(), rel=1e-12, abs=1e-12)
    abscissa, lift_mm = bars['/recent/x'][-1]      # static: the last window replaces the rest
    n = int(round(0.01 * 20000)) + 1
    assert lift_mm.size == n and abscissa[-1] == pytest.approx(0.0, abs=1e-6)
    end = np.flatnonzero(traj.t <= logger._next_spectrum - config.spectrum_period + 1e-12)[-1]
    np.testing.assert_allclose(lift_mm, traj.y[end - n + 1:end + 1, 0] * 1e3, rtol=1e-6)


def test_simulate_writes_an_rrd_and_refuses_a_bad_sink(tmp_path):
    path = tmp_path / 'sim.rrd'
    out = json.loads(run_cli('simulate', '--q', '50', '--duration', '0.02', '--rerun',
                             f'save:{path}', '--json').stdout)
    series, _, _, _ = read_rrd(path)
    assert series['/signals/x'][0].size == 401            # short runs: every sample
    assert out['final']['x'] >= 0
    run_cli('simulate', '--q', '50', '--duration', '0.02', '--rerun', f'save:{path}',
            '--overview-hz', '1000', '--json')
    series, _, _, _ = read_rrd(path)
    assert series['/signals/x'][0].size <= 2 * 21
    proc = run_cli('simulate', '--overview-hz', '-1', '--rerun', f'save:{path}', check=False)
    assert proc.returncode == 2 and '--overview-hz = -1 Hz' in proc.stderr
    proc = run_cli('simulate', '--rerun', 'bogus', check=False)
    assert proc.returncode == 2 and 'unknown Rerun sink' in proc.stderr


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def test_the_grpc_server_listens_on_localhost_only():
    port = _free_port()
    stream = open_stream(f'serve:{port}')
    try:
        deadline = time.monotonic() + 10
        listening = []
        while not listening and time.monotonic() < deadline:
            listening = [c.laddr for c in psutil.net_connections('tcp')
                         if c.status == psutil.CONN_LISTEN and c.laddr.port == port]
            time.sleep(0.1)
        assert listening and all(addr.ip == '127.0.0.1' for addr in listening), listening
    finally:
        stream.disconnect()


def test_view_puts_a_recording_on_the_dashboard_even_a_truncated_one(tmp_path):
    from conftest import REPO
    sample = REPO / 'recordings' / 'sample_chatter.mcap'
    out = json.loads(run_cli('view', str(sample), '--rerun', f'save:{tmp_path / "s.rrd"}',
                             '--json').stdout)
    assert out['samples'] == 12001 and out['alarms'] == 1 and out['integrity'] == 'complete'
    assert out['overview_hz'] == 0                        # 0.6 s: every sample
    series, names, rows, blueprints = read_rrd(tmp_path / 's.rrd')
    assert series['/signals/x'][0].size == 12001 and rows['/alarms'] == 1 and blueprints == 1
    out = json.loads(run_cli('view', str(sample), '--rerun', f'save:{tmp_path / "d.rrd"}',
                             '--overview-hz', '500', '--json').stdout)
    series, _, _, _ = read_rrd(tmp_path / 'd.rrd')
    assert out['overview_hz'] == 500 and series['/signals/x'][0].size <= 2 * 301
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(sample.read_bytes()[:int(sample.stat().st_size * 0.5)])
    out = json.loads(run_cli('view', str(cut), '--rerun', f'save:{tmp_path / "c.rrd"}',
                             '--json').stdout)
    assert out['integrity'] == 'truncated' and 0 < out['samples'] < 12001
    proc = run_cli('view', str(tmp_path / 'missing.mcap'), '--rerun', 'save:x.rrd',
                   check=False)
    assert proc.returncode == 2 and 'no recording at' in proc.stderr


def test_bad_sinks_are_refused_and_spawned_viewers_listen_on_localhost():
    from valve_twin.io.rerun_views import viewer_command
    for bad in ('none:', 'spawn:', 'connect:foo', 'connect:http://x:1/proxy'):
        with pytest.raises(SinkError):
            parse_sink(bad)
    assert parse_sink('connect:rerun+http://127.0.0.1:9000/proxy')[1].endswith(':9000/proxy')
    cmd = viewer_command(9877, '1GiB')
    assert cmd[cmd.index('--bind') + 1] == '127.0.0.1' and '--memory-limit' in cmd
    proc = run_cli('simulate', '--duration', '0.01', '--rerun', 'save:/proc/nope/x.rrd',
                   check=False)
    assert proc.returncode == 2 and 'cannot open' in proc.stderr and 'Traceback' not in \
        proc.stderr


def test_time_going_back_restarts_the_phase_and_spectrum_windows(tmp_path):
    path = tmp_path / 'loop.rrd'
    logger = DashboardLogger(open_stream(f'save:{path}'), FULL_RATE)
    t = np.arange(4000) / 20000.0
    block = np.column_stack([t, 1e-3 * np.sin(4000 * t), np.cos(t), 1e6 + t, np.ones_like(t)])
    logger.telemetry(block)
    phases = logger._next_phase
    logger.telemetry(block[:400])                  # a replay loop: t starts again at 0
    assert logger._next_phase < phases             # redrawn at once, not after 0.2 s
    assert logger._recent[:, 0].max() <= block[399, 0]
    logger.close()


def test_the_overview_flushes_its_last_bucket_when_time_goes_back(tmp_path):
    path = tmp_path / 'loop_overview.rrd'
    logger = DashboardLogger(open_stream(f'save:{path}'),
                             VizConfig(sink='none', overview_hz=1000.0))
    t = np.arange(2000) / 20000.0                    # 0 .. 0.09995 s
    block = np.column_stack([t, 1e-3 * np.sin(4000 * t), np.cos(t), 1e6 + t,
                             np.ones_like(t)])
    logger.telemetry(np.concatenate([block, block[:400]]))   # goes back inside one block
    assert logger._pending[:, 0].max() <= block[399, 0]      # only the second pass waits
    logger.close()
    series, _, _, _ = read_rrd(path)
    times, lift = series['/signals/x']
    first_pass_last_bucket = times[times >= 0.099]
    assert first_pass_last_bucket.size >= 1                  # flushed, not lost
    assert lift.max() == pytest.approx(block[:, 1].max() * 1e3, rel=1e-12)
    assert times.size <= 2 * (100 + 20)                      # min/max per bucket, both passes
