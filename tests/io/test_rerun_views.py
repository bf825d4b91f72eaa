"""Rerun views: sinks, the dashboard blueprint, a saved .rrd read back with Rerun's reader."""

from __future__ import annotations

import json
import socket
import time

import numpy as np
import psutil
import pytest

from conftest import run_cli
from valve_twin.contract import OUTPUT_RATE_HZ, P, T, V, X
from valve_twin.core.flow_input import constant_flow
from valve_twin.core.model import LPM, ValveModel
from valve_twin.core.params import ValveParams
from valve_twin.io.log_config import VizConfig
from valve_twin.io.rerun_sinks import parse_sink, SinkError
from valve_twin.io.rerun_views import DashboardLogger, open_stream, SIGNALS

FULL_RATE = VizConfig(sink='none', overview_hz=0.0)


def read_rrd(path):
    """{entity: (sim times [s], values)} of the timed scalar entities, the static series
    names, the other timed entities' row counts, the number of blueprints."""
    from rerun.chunk import RrdReader
    reader = RrdReader(path)
    series: dict[str, list] = {}
    names: dict[str, str] = {}
    rows: dict[str, int] = {}
    for chunk in reader.stream().to_chunks():
        batch = chunk.to_record_batch()
        columns = batch.schema.names
        if chunk.is_static:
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
    series, _, _, blueprints = read_rrd(path)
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
    from valve_twin.io.rerun_views import padded_range, PlotFrame
    drawn = np.array(_cells(path, '/recent', 'LineStrips2D:strips')[-1][-1])   # static: the
    n = int(round(0.01 * OUTPUT_RATE_HZ)) + 1                               # last window
    end = np.flatnonzero(traj.t <= logger._next_spectrum - config.spectrum_period + 1e-12)[-1]
    ms = (traj.t[end - n + 1:end + 1] - traj.t[end]) * 1e3
    mm = traj.y[end - n + 1:end + 1, 0] * 1e3
    frame = PlotFrame((ms[0], 0.0), padded_range(mm, 0.01), '', '')
    assert drawn.shape == (n, 2)                   # every sample of the window, in order
    np.testing.assert_allclose(drawn, frame.to_canvas(ms, mm), atol=1e-3)
    assert 'ms before the latest sample' in _cells(path, '/recent', 'Points2D:labels')[-1]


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
    assert proc.returncode == 2 and 'missing.mcap' in proc.stderr and 'no recording' in \
        proc.stderr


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
    assert proc.returncode == 2 and 'save:/proc/nope/x.rrd: cannot' in proc.stderr and \
        'Traceback' not in proc.stderr


def test_time_going_back_restarts_the_phase_and_spectrum_windows(tmp_path):
    path = tmp_path / 'loop.rrd'
    logger = DashboardLogger(open_stream(f'save:{path}'), FULL_RATE)
    t = np.arange(4000) / OUTPUT_RATE_HZ
    block = np.column_stack([t, 1e-3 * np.sin(4000 * t), np.cos(t), 1e6 + t, np.ones_like(t)])
    logger.telemetry(block)
    phases = logger._next_phase
    logger.telemetry(block[:400])                  # a replay loop: t starts again at 0
    assert logger._next_phase < phases             # redrawn at once, not after 0.2 s
    assert logger._recent[:, T].max() <= block[399, T]
    logger.close()


def test_the_overview_flushes_its_last_bucket_when_time_goes_back(tmp_path):
    path = tmp_path / 'loop_overview.rrd'
    logger = DashboardLogger(open_stream(f'save:{path}'),
                             VizConfig(sink='none', overview_hz=1000.0))
    t = np.arange(2000) / OUTPUT_RATE_HZ             # 0 .. 0.09995 s
    block = np.column_stack([t, 1e-3 * np.sin(4000 * t), np.cos(t), 1e6 + t,
                             np.ones_like(t)])
    logger.telemetry(np.concatenate([block, block[:400]]))   # goes back inside one block
    assert logger._pending[:, T].max() <= block[399, T]      # only the second pass waits
    logger.close()
    series, _, _, _ = read_rrd(path)
    times, lift = series['/signals/x']
    first_pass_last_bucket = times[times >= 0.099]
    assert first_pass_last_bucket.size >= 1                  # flushed, not lost
    assert lift.max() == pytest.approx(block[:, X].max() * 1e3, rel=1e-12)
    assert times.size <= 2 * (100 + 20)                      # min/max per bucket, both passes


def _cells(path, entity: str, column: str) -> list:
    """Every logged value of the component column of the entity (static and timed), in
    logging order."""
    from rerun.chunk import RrdReader
    out = []
    for chunk in RrdReader(path).stream().to_chunks():
        if chunk.entity_path != entity:
            continue
        batch = chunk.to_record_batch()
        if column in batch.schema.names:
            out += [c for c in batch.column(column).to_pylist() if c is not None]
    return out


def test_the_drawn_plots_have_labelled_axes_the_bands_and_a_spectrogram(tmp_path, chatter_run):
    from valve_twin.io.rerun_views import BANDS_HZ, CANVAS_H, CANVAS_W
    traj = chatter_run                              # F_0 = 30 N: chatters at about 2.15 kHz
    path = tmp_path / 'plots.rrd'
    logger = DashboardLogger(open_stream(f'save:{path}'), FULL_RATE)
    logger.trajectory(traj.t, traj.y, traj.q)
    logger.close()
    phase = _cells(path, '/phase', 'Points2D:labels')[-1]
    assert 'lift x [mm]' in phase and 'velocity v [m/s]' in phase
    strips = _cells(path, '/phase', 'LineStrips2D:strips')[-1]
    orbit = np.array(strips[-1])                    # the orbit, last: inside the box
    assert orbit.shape[0] > 100 and orbit[:, 0].min() >= 0 and orbit[:, 0].max() <= CANVAS_W
    assert np.ptp(orbit[:, 0]) > 0.5 * CANVAS_W and np.ptp(orbit[:, 1]) > 0.5 * CANVAS_H
    spectrum = _cells(path, '/spectrum', 'Points2D:labels')[-1]
    assert {'100', '1000', '10000'} <= set(spectrum)            # decades: a log axis
    assert 'f [Hz] (log)' in spectrum and any('dB' in label for label in spectrum)
    for lo, hi in BANDS_HZ.values():
        assert any(f'{lo:.0f}-{hi:.0f} Hz' in label for label in spectrum)
    assert len(_cells(path, '/spectrum', 'Boxes2D:half_sizes')[-1]) == 2
    image = _cells(path, '/spectrogram', 'Image:buffer')[-1][0]
    fmt = _cells(path, '/spectrogram', 'Image:format')[-1][0]
    assert fmt['width'] == CANVAS_W and fmt['height'] == CANVAS_H
    pixels = np.array(image, dtype=np.uint8).reshape(int(CANVAS_H), int(CANVAS_W), 3)
    brightest = int(np.argmax(pixels[:, -1].astype(int).sum(axis=1)))   # in the last column
    f_top = (1 - brightest / (CANVAS_H - 1)) * 5000.0                    # rows: 5 kHz at top
    assert 2000.0 <= f_top <= 2300.0
    labels = _cells(path, '/spectrogram', 'Points2D:labels')[-1]
    assert 'sim time [s]' in labels and 'f [Hz]' in labels
    series, _, _, _ = read_rrd(path)
    t, hz = series['/chatter/dominant_hz']
    assert t.size >= 1 and np.all((hz[t > 0.05] > 2000.0) & (hz[t > 0.05] < 2300.0))


def test_sali_is_shown_as_log10_beside_lambda_1(tmp_path):
    path = tmp_path / 'chaos.rrd'
    logger = DashboardLogger(open_stream(f'save:{path}'), FULL_RATE)
    logger.figures(0.1, 120.0, 1e-9)
    logger.figures(0.2, 80.0, 0.5)
    logger.close()
    series, names, _, _ = read_rrd(path)
    np.testing.assert_allclose(series['/chaos/sali'][1], [-9.0, np.log10(0.5)])
    np.testing.assert_allclose(series['/chaos/lambda_1'][1], [120.0, 80.0])
    assert names['/chaos/sali'] == 'log10 SALI'


def test_the_monitors_margin_and_warning_reach_the_dashboard(tmp_path):
    """The monitor's diagnostics as the viz node gets them: the margin as two series (an
    infinite distance not drawn), a warning and the alarm once each in the text log."""
    from valve_twin.io.rerun_views import MonitorFigures
    path = tmp_path / 'margin.rrd'
    logger = DashboardLogger(open_stream(f'save:{path}'), FULL_RATE)
    figures = MonitorFigures(logger)
    quiet = {'window_end_sim_time': '0.1', 'margin_growth_rate': '-250.0',
             'margin_distance_lpm': 'inf'}
    warned = {'window_end_sim_time': '0.2', 'margin_growth_rate': '-20.0',
              'margin_distance_lpm': '4.5', 'last_warning_change_sim_time': '0.2',
              'warning': 'true', 'warning_onset_sim_time': '0.28'}
    alarmed = {**warned, 'window_end_sim_time': '0.3', 'margin_growth_rate': '180.0',
               'margin_distance_lpm': '0.0', 'last_alarm_change_sim_time': '0.3',
               'alarm': 'true', 'label': 'periodic', 'dominant_hz': '2150'}
    for values in (quiet, warned, warned, alarmed, alarmed):      # repeats: logged once
        figures.push(values, 0.0)
    logger.close()
    series, names, rows, _ = read_rrd(path)
    np.testing.assert_allclose(series['/stability/growth_rate'][1], [-250.0, -20.0, 180.0])
    np.testing.assert_allclose(series['/stability/distance'][0], [0.2, 0.3])
    np.testing.assert_allclose(series['/stability/distance'][1], [4.5, 0.0])
    assert '[1/s]' in names['/stability/growth_rate']
    texts = [t for chunk in _cells(path, '/alarms', 'TextLog:text') for t in chunk]
    assert texts == ['chatter warning: the twin chatters from sim t = 0.2800 s',
                     'chatter alarm raised: periodic, 2150 Hz']


def test_live_series_come_from_the_envelope_and_q_from_the_telemetry(tmp_path):
    path = tmp_path / 'live.rrd'
    logger = DashboardLogger(open_stream(f'save:{path}'),
                             VizConfig(sink='none', overview_hz=1000.0),
                             series_source='envelope', probe=True)
    t = np.arange(1, 2001) / OUTPUT_RATE_HZ        # 0.1 s of telemetry
    block = np.column_stack([t, 1e-3 * (1 + np.sin(2 * np.pi * 700 * t)), np.cos(t),
                             1e6 + t, np.full_like(t, 1e-3)])
    ends = t[19::20]                                # the envelope: 1 ms intervals
    env = np.column_stack([ends] + [g(block[:, c].reshape(-1, 20), axis=1)
                                    for c in (X, V, P) for g in (np.min, np.max)])
    for k in range(5):
        logger.telemetry(block[400 * k:400 * (k + 1)])
        logger.envelope(env[20 * k:20 * (k + 1)])
    logger.close()
    series, _, _, _ = read_rrd(path)
    times, lift = series['/signals/x']
    assert times.size == 2 * env.shape[0] and np.all(np.diff(times) > 0)
    np.testing.assert_allclose(lift[0::2], env[:, 1] * 1e3)        # min, then max
    np.testing.assert_allclose(lift[1::2], env[:, 2] * 1e3)
    np.testing.assert_allclose(times[1::2], env[:, 0], atol=1e-9)  # max at the interval end
    assert series['/signals/p'][1].max() == pytest.approx(env[:, 6].max() * 1e-6)
    assert series['/signals/q'][0].size > 0                        # Q: the overview
    assert logger.envelope_rows == env.shape[0] and logger.samples == t.size


def test_the_lag_probe_reads_back_from_a_scaled_screenshot():
    from valve_twin.io.rerun_views import lag_probe_image, read_lag_probe
    for t in (0.0, 0.37, 12.34, 600.0):
        image = np.kron(lag_probe_image(t), np.ones((9, 13, 1), dtype=np.uint8))
        shot = np.zeros((300, 500, 3), dtype=np.int16)
        shot[100:100 + image.shape[0], 40:40 + image.shape[1]] = image
        assert read_lag_probe(shot) == pytest.approx(t, abs=1e-9)
    assert read_lag_probe(np.zeros((100, 100, 3), dtype=np.int16)) is None


def test_nice_ticks_are_round_and_inside():
    from valve_twin.io.rerun_views import nice_ticks, PlotFrame
    np.testing.assert_allclose(nice_ticks(0.0, 1.7), [0.0, 0.5, 1.0, 1.5])
    np.testing.assert_allclose(nice_ticks(-0.03, 0.041), [-0.02, 0.0, 0.02, 0.04])
    frame = PlotFrame((50.0, 10000.0), (0.0, 1.0), 'f', 'y', x_log=True)
    assert frame.x_ticks().tolist() == [50, 100, 200, 500, 1000, 2000, 5000, 10000]


def test_the_live_envelope_merges_into_coarser_intervals(tmp_path):
    path = tmp_path / 'merged.rrd'
    logger = DashboardLogger(open_stream(f'save:{path}'), VizConfig(sink='none'),
                             series_source='envelope', envelope_hz=100.0, send_s=0.05)
    ends = np.arange(1, 101) / 1000.0                   # 0.1 s of 1 ms rows
    rng = np.random.default_rng(1)
    low = rng.uniform(0, 1e-3, (100, 3))
    env = np.column_stack([ends] + [c for k in range(3) for c in (low[:, k],
                                                                  low[:, k] + 1e-4)])
    for k in range(5):
        logger.envelope(env[20 * k:20 * (k + 1)])
    logger.close()
    series, _, _, _ = read_rrd(path)
    times, lift = series['/signals/x']
    assert times.size == 2 * 10                          # 10 ms intervals: min and max each
    np.testing.assert_allclose(times[1::2], np.arange(1, 11) / 100.0, atol=1e-9)
    np.testing.assert_allclose(lift[0::2], env[:, 1].reshape(10, 10).min(axis=1) * 1e3)
    np.testing.assert_allclose(lift[1::2], env[:, 2].reshape(10, 10).max(axis=1) * 1e3)


def test_live_ticks_send_each_stream_in_one_chunk_a_tick(tmp_path, monkeypatch):
    """tick_wall_s: between ticks nothing goes out; at a tick each series in one chunk, the
    drawn views when draw_wall_s has passed, the probe last; nothing is lost."""
    from valve_twin.io import rerun_views
    from rerun.chunk import RrdReader
    clock = {'now': 0.0}
    monkeypatch.setattr(rerun_views.time, 'monotonic', lambda: clock['now'])
    path = tmp_path / 'ticks.rrd'
    logger = DashboardLogger(open_stream(f'save:{path}'),
                             VizConfig(sink='none', overview_hz=1000.0),
                             series_source='envelope', probe=True, envelope_hz=100.0,
                             tick_wall_s=1.0, draw_wall_s=2.0)
    t = np.arange(1, 60001) / OUTPUT_RATE_HZ       # 3 s of telemetry, 20 ms blocks
    block = np.column_stack([t, 1e-3 * (1 + np.sin(2 * np.pi * 700 * t)), np.cos(t),
                             1e6 + t, np.full_like(t, 1e-3)])
    env = np.column_stack([t[19::20]] + [g(block[:, c].reshape(-1, 20), axis=1)
                                         for c in (X, V, P) for g in (np.min, np.max)])
    for k in range(150):                            # at RTF 1: a tick every 50 blocks
        clock['now'] = 0.02 * (k + 1)
        logger.telemetry(block[400 * k:400 * (k + 1)])
        logger.envelope(env[20 * k:20 * (k + 1)])
        if k % 25 == 0:
            logger.figures(float(block[400 * k, 0]), 50.0, 1e-3)
    logger.close()
    chunks: dict[str, int] = {}
    for chunk in RrdReader(path).stream().to_chunks():
        chunks[chunk.entity_path] = chunks.get(chunk.entity_path, 0) + 1
    ticks = 3 + 1                                   # 3 ticks and the close
    for entity in ('/signals/x', '/signals/v', '/signals/p', '/chaos/sali'):
        assert chunks[entity] - 1 <= ticks          # (+1: its static style)
    assert chunks['/spectrum'] <= 3 and chunks['/phase'] <= 3   # t = 0 (first), 2 s, close
    series, _, _, _ = read_rrd(path)
    times, lift = series['/signals/x']
    assert times.size == 2 * 300                    # 3 s at 10 ms intervals: min and max
    assert lift.max() == pytest.approx(env[:, 2].max() * 1e3)
    assert series['/signals/q'][0].max() == pytest.approx(3.0, abs=0.011)
    np.testing.assert_allclose(series['/chaos/sali'][1], [-3.0] * 6)
    assert logger.samples == t.size
