"""Benchmark of the Rerun views: the dashboard logger, the viz node, the web viewer.

Not a test: one run of each part on this machine.

1. logger: DashboardLogger writing 20 kHz telemetry blocks (400 samples per 20 ms chunk;
   x, v, p, Q with send_columns, the phase portrait every 50 ms, the spectrum every
   100 ms) to a FileSink, as fast as it goes: samples/s on one core, bytes per sim s.
2. graph: `valve-twin up --rerun save:...` at RTF 1 (baseline valve, dyno sine, 20 kHz)
   for --duration s: the viz node's CPU share of one core (from its first block), samples
   logged vs published, the .rrd's bytes per simulated second.

3. recording: `valve-twin view recordings/sample_chatter.mcap --rerun save:...` served with
   `rerun --serve-web` and opened in headless Chromium (software rendering): a screenshot.
4. live: the graph at RTF 1 with the viz node serving (`sink:=serve:PORT`,
   `lag_probe:=true`) and the web viewer in headless Chromium connected to it: every 2 s a
   screenshot; the sim time the lag probe shows in it (a 16-bit code of the latest sim
   time the viewer has drawn, `rerun_views.lag_probe_image`) against the sim time on
   /clock right after the capture is the viewer's lag. The resolution is the capture's
   own time (about a second under software rendering) plus the 10 ms code.

5. fed: the same web viewer on a dashboard this process feeds at RTF 1 (a synthetic 743 Hz
   chatter on an 8 Hz flow sine, 20 ms chunks and their envelope, served as the viz node
   serves) without the ROS graph; `--before CHECKOUT` feeds the dashboard of that checkout
   (its rerun_views.py, telemetry only as its viz node did, with the probe added), so both
   are measured the same way. `--send-s`/`--draw-s` try other live settings.

    .venv/bin/python bench/viz.py [--parts logger,graph,recording,live,fed] [--duration 60]
        [--figures docs/figures] [--before DIR] [--json FILE]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import urllib.parse
import urllib.request
from pathlib import Path

import numpy as np

from valve_twin.contract import CLOCK, N_TELEMETRY, OUTPUT_RATE_HZ, P, T, V, X

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'tests'))
from devtools import (DevTools, free_port, pixels_of,  # noqa: E402  (the tests' helpers)
                      wait_for_port)


def logger_throughput(seconds_sim: float = 20.0) -> dict:
    from valve_twin.io.rerun_views import DashboardLogger, open_stream
    n = 400
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / 'bench.rrd'
        logger = DashboardLogger(open_stream(f'save:{path}'))
        start = time.process_time()
        for k in range(int(seconds_sim / 0.02)):
            t = k * 0.02 + np.arange(n) / OUTPUT_RATE_HZ
            block = np.column_stack([t, 1e-3 * (1 + np.sin(2e4 * t)) * 0.8, np.cos(t),
                                     1e6 + t, np.full(n, 1e-3)])
            logger.telemetry(block)
        logger.close()
        cpu = time.process_time() - start
        size = path.stat().st_size
    samples = logger.samples
    return {'samples': samples, 'cpu_s': cpu, 'samples_per_s': samples / cpu,
            'realtime_factor': seconds_sim / cpu, 'bytes_per_sim_s': size / seconds_sim}


def graph_run(duration: float) -> dict:
    from valve_twin.nodes.graph_launcher import GraphOptions, launch_graph
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / 'graph.rrd'
        summary = launch_graph(GraphOptions(duration=duration, domain_id=73,
                                            viz_args=['-p', f'sink:="save:{path}"']))
        size = path.stat().st_size if path.exists() else 0
    viz = summary['viz']
    return {'duration_s': summary['duration_s'], 'rtf_achieved': summary['rtf_achieved'],
            'samples_published': summary['samples_published'],
            'samples_logged': int(viz.get('samples', '0')),
            'viz_cpu_percent': float(viz.get('cpu_percent', 'nan')),
            'rrd_bytes_per_sim_s': size / max(summary['sim_time_s'], 1e-9),
            'exit_codes': summary['exit_codes']}


# ---- the web viewer in headless Chromium: screenshots and the live lag --------------------

CHROMIUM_FLAGS = ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic',
                  '--no-first-run', '--disable-background-networking',
                  '--disable-component-update', '--disable-sync',
                  '--remote-debugging-address=127.0.0.1', '--remote-allow-origins=*']
FRAME_COUNTER = ('window.__frames = 0; const raf = window.requestAnimationFrame.bind(window);'
                 'window.requestAnimationFrame = (cb) => raf((t) => { window.__frames++;'
                 ' return cb(t); });')      # the viewer's frames (eframe paints in rAF)
SERIES_COLORS = {'x': (230, 80, 60), 'v': (60, 140, 230), 'p': (90, 180, 90)}


def group_cpu_s(pgid: int) -> float:
    """CPU seconds (user + system) of the live processes of process group pgid."""
    tick = os.sysconf('SC_CLK_TCK')
    total = 0.0
    for stat in Path('/proc').glob('[0-9]*/stat'):
        try:
            fields = stat.read_text().rsplit(')', 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid:                     # (fields after the name: state=0)
            total += (int(fields[11]) + int(fields[12])) / tick
    return total


def chromium_cpu_s(pgid: int) -> dict[str, float]:
    """CPU seconds of Chromium's processes in group pgid by their --type (renderer, gpu-process,
    ...; 'browser' without one)."""
    tick = os.sysconf('SC_CLK_TCK')
    out: dict[str, float] = {}
    for proc in Path('/proc').glob('[0-9]*'):
        try:
            fields = (proc / 'stat').read_text().rsplit(')', 1)[1].split()
            args = (proc / 'cmdline').read_bytes().replace(b'\0', b' ').split()
        except OSError:
            continue
        if int(fields[2]) != pgid:
            continue
        kind = next((a.decode()[7:] for a in args if a.startswith(b'--type=')), 'browser')
        out[kind] = out.get(kind, 0.0) + (int(fields[11]) + int(fields[12])) / tick
    return out


def load_average() -> float:
    """The 1-minute load average."""
    return float(Path('/proc/loadavg').read_text().split()[0])


def _stop_group(proc: subprocess.Popen) -> None:
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=10)
            return
        except subprocess.TimeoutExpired:
            continue


@contextlib.contextmanager
def web_viewer(grpc_url: str | None = None, rrd: Path | None = None,
               size: tuple[int, int] = (1600, 1000)):
    """Rerun's web viewer (`rerun --serve-web`, 127.0.0.1) opened in headless Chromium on
    grpc_url (a running server) or on the rrd it serves; yields the DevTools page. Both
    process groups are stopped on exit."""
    import tempfile as _tempfile
    chromium = shutil.which('chromium') or shutil.which('chromium-browser')
    if chromium is None:
        raise RuntimeError('Chromium is not installed (apt-get install -y chromium)')
    web, grpc, cdp = free_port(), free_port(), free_port()
    exe = str(Path(sys.executable).with_name('rerun'))
    viewer = subprocess.Popen([exe, '--serve-web', '--bind', '127.0.0.1', '--web-viewer-port',
                               str(web), '--port', str(grpc)] + ([str(rrd)] if rrd else []),
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True)
    chrome = None
    with _tempfile.TemporaryDirectory() as profile:
        try:
            wait_for_port(web, timeout=180.0)
            chrome = subprocess.Popen(
                [chromium, *CHROMIUM_FLAGS, f'--user-data-dir={profile}',
                 f'--remote-debugging-port={cdp}', f'--window-size={size[0]},{size[1]}',
                 'about:blank'],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
            page = DevTools(cdp, timeout=120.0)
            source = urllib.parse.quote(grpc_url or f'rerun+http://127.0.0.1:{grpc}/proxy',
                                        safe='')
            page.call('Page.enable')
            page.call('Page.addScriptToEvaluateOnNewDocument', source=FRAME_COUNTER)
            page.call('Page.navigate', url=f'http://127.0.0.1:{web}/?url={source}')
            page.groups = {'chromium': chrome.pid, 'web_server': viewer.pid}
            yield page
        finally:
            for proc in (chrome, viewer):
                if proc is not None:
                    _stop_group(proc)


def wait_for_series(page: DevTools, timeout: float = 120.0, settle_s: float = 4.0
                    ) -> tuple[bytes, dict]:
    """Screenshots until x, v and p show (thousands of pixels of their colours), then one
    more after settle_s (the other views fill in); that PNG and the pixel counts."""
    deadline = time.monotonic() + timeout
    counts: dict = {}
    while time.monotonic() < deadline:
        time.sleep(2.0)
        _, image = page.screenshot()
        counts = {k: pixels_of(image, c) for k, c in SERIES_COLORS.items()}
        if all(n > 2000 for n in counts.values()):
            break
    time.sleep(settle_s)
    png, image = page.screenshot()
    return png, {k: pixels_of(image, c) for k, c in SERIES_COLORS.items()}


def recording_screenshot(mcap: Path, png: Path) -> dict:
    """`valve-twin view MCAP --rerun save:...` opened in the web viewer: the PNG."""
    with tempfile.TemporaryDirectory() as tmp:
        rrd = Path(tmp) / 'recording.rrd'
        subprocess.run([str(Path(sys.executable).with_name('valve-twin')), 'view', str(mcap),
                        '--rerun', f'save:{rrd}'], check=True, capture_output=True)
        with web_viewer(rrd=rrd) as page:
            data, counts = wait_for_series(page)
    png.write_bytes(data)
    return {'png': str(png), 'pixels': counts}


class SimClock:
    """The live graph's sim time from /clock, in a thread of its own (its own context)."""

    def __init__(self, domain_id: int) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rosgraph_msgs.msg import Clock
        from valve_twin.nodes.graph_topics import DEFAULT_QOS
        self.latest = None
        self.ctx = rclpy.context.Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        self.node = rclpy.create_node('viz_bench_clock', context=self.ctx)
        self.node.create_subscription(Clock, CLOCK, self._on_clock, DEFAULT_QOS)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _on_clock(self, msg) -> None:
        self.latest = msg.clock.sec + 1e-9 * msg.clock.nanosec

    def _spin(self) -> None:
        while self.ctx.ok():
            try:
                self.executor.spin_once(timeout_sec=0.1)
            except Exception:          # the context went down under spin_once
                return

    def close(self) -> None:
        import rclpy
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)


def live_lag(duration: float, png: Path | None, label: str,
             sink_port: int | None = None, domain: int = 77,
             viz_args: list[str] | None = None, frames: Path | None = None,
             profile: Path | None = None, size: tuple[int, int] = (1600, 1000),
             every_s: float = 2.0) -> dict:
    """The graph at RTF 1 for duration s, its viz node serving on 127.0.0.1 with the lag
    probe, the web viewer in headless Chromium on it: every few seconds a screenshot, the
    sim time its probe shows against the sim time on /clock right after it; the lag's
    samples, the screenshot at the end (png)."""
    from valve_twin.io.rerun_views import read_lag_probe
    from valve_twin.nodes.graph_launcher import GraphOptions, launch_graph
    port = sink_port or free_port()
    samples: list[dict] = []
    result: dict = {'label': label}

    def watch() -> None:
        try:
            wait_for_port(port, timeout=300)
            clock = SimClock(domain)
            try:
                with web_viewer(f'rerun+http://127.0.0.1:{port}/proxy', size=size) as page:
                    t0 = time.monotonic()
                    cpu0 = {k: group_cpu_s(g) for k, g in page.groups.items()}
                    by_type0 = chromium_cpu_s(page.groups['chromium'])
                    profiling = False
                    last_png = None
                    while time.monotonic() - t0 < duration - 3:
                        time.sleep(every_s)
                        data, image = page.screenshot()
                        sim_now = clock.latest
                        shown = read_lag_probe(image)
                        frames_now = page.call('Runtime.evaluate', expression='window.__frames'
                                               ).get('result', {}).get('value')
                        samples.append({'wall_s': round(time.monotonic() - t0, 2),
                                        'frames': frames_now,
                                        'sim_now_s': sim_now, 'shown_s': shown,
                                        'lag_s': None if shown is None or sim_now is None
                                        else round(sim_now - shown, 3),
                                        'load': load_average()})
                        last_png = data
                        if profile is not None and shown is not None and not profiling:
                            page.call('Profiler.enable')
                            page.call('Profiler.start')
                            profiling = True
                        if frames is not None:
                            frames.mkdir(parents=True, exist_ok=True)
                            (frames / f'live_{len(samples):03d}.png').write_bytes(data)
                    wall = time.monotonic() - t0
                    result['cpu_percent'] = {
                        k: round(100 * (group_cpu_s(g) - cpu0[k]) / wall, 1)
                        for k, g in page.groups.items()}
                    by_type = chromium_cpu_s(page.groups['chromium'])
                    result['chromium_cpu_percent'] = {
                        k: round(100 * (v - by_type0.get(k, 0.0)) / wall, 1)
                        for k, v in by_type.items()}
                    if profiling:
                        profile.write_text(json.dumps(page.call('Profiler.stop')['profile']))
                    if png is not None and last_png is not None:
                        png.write_bytes(last_png)
            finally:
                clock.close()
        except Exception as exc:                       # reported, not raised in a thread
            result['error'] = f'{type(exc).__name__}: {exc}'

    thread = threading.Thread(target=watch, daemon=True)
    thread.start()
    load0 = load_average()
    summary = launch_graph(GraphOptions(duration=duration, domain_id=domain, viz_args=[
        '-p', f'sink:="serve:{port}"', '-p', 'lag_probe:=true', *(viz_args or [])]))
    thread.join(timeout=60)
    lags = np.array([s['lag_s'] for s in samples if s['lag_s'] is not None])
    result.update({'load_start': load0, 'load_end': load_average(),
                   'samples': samples, 'rtf_achieved': summary['rtf_achieved'],
                   'viz': summary.get('viz', {}), 'exit_codes': summary['exit_codes']})
    if lags.size:
        result.update({'lag_median_s': float(np.median(lags)), 'lag_max_s': float(lags.max()),
                       'lag_last_s': float(lags[-1]), 'probes_read': int(lags.size),
                       'screenshots': len(samples)})
    return result


def synthetic_chunk(k: int, n: int = 400, rate: float = OUTPUT_RATE_HZ) -> np.ndarray:
    """Chunk k of a chattering valve's telemetry at 20 kHz (t, x, v, p, q in SI): a 743 Hz
    lift oscillation on an 8 Hz flow sine, the stream the live graph publishes."""
    t = (k * n + np.arange(1, n + 1)) / rate
    q = (60 + 40 * np.sin(2 * np.pi * 8 * t)) / 60000.0
    mean = 0.6e-3 + 6e-3 * q
    x = np.maximum(mean + 0.4e-3 * np.sin(2 * np.pi * 743 * t), 0.0)
    v = np.gradient(x, t)
    p = 8e6 + 2e6 * np.sin(2 * np.pi * 743 * t + 1.0)
    return np.column_stack([t, x, v, p, q])


def envelope_of(chunk: np.ndarray, per: int = 20) -> np.ndarray:
    """The sim's /valve/envelope rows of a chunk: t (interval end), x, v, p min and max."""
    m = chunk[:chunk.shape[0] // per * per].reshape(-1, per, N_TELEMETRY)
    return np.column_stack([m[:, -1, T]] + [f(m[:, :, c], axis=1) for c in (X, V, P)
                                            for f in (np.min, np.max)])


def _old_logger_module(tree: Path):
    """rerun_views of another checkout (the dashboard before), with the lag probe added:
    a probe image after every telemetry block and a probe view under its dashboard."""
    import importlib.util
    import rerun as rr
    import rerun.blueprint as rrb
    from valve_twin.io import rerun_views as new
    spec = importlib.util.spec_from_file_location(
        'rerun_views_before', tree / 'valve_twin' / 'io' / 'rerun_views.py')
    old = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = old                 # (its dataclasses look themselves up)
    spec.loader.exec_module(old)
    blueprint = old.dashboard_blueprint

    def with_probe(*args, **kwargs):
        root = blueprint(*args, **kwargs).root_container
        return rrb.Blueprint(rrb.Vertical(root, rrb.Spatial2DView(origin='/probe'),
                                          row_shares=[9, 1]), collapse_panels=True)

    old.dashboard_blueprint = with_probe
    telemetry = old.DashboardLogger.telemetry

    def probed(self, block):
        telemetry(self, block)
        self.stream.log('probe', rr.Image(new.lag_probe_image(float(block[-1, 0]))),
                        static=True)

    old.DashboardLogger.telemetry = probed
    return old


def fed_lag(duration: float, png: Path | None, before: Path | None = None,
            send_s: float | None = None, draw_s: float | None = None,
            size: tuple[int, int] = (1600, 1000), tick_s: float | None = None) -> dict:
    """The web viewer on a dashboard fed at RTF 1 by this process (synthetic_chunk every
    20 ms of wall time, its envelope as the live graph sends it), without the ROS graph:
    the viewer's lag behind the feed from its probe, every few seconds. before: the
    dashboard of that checkout instead (fed telemetry only, as its viz node was)."""
    from valve_twin.io import rerun_views as views
    from valve_twin.io.log_config import VizConfig
    port = free_port()
    module = _old_logger_module(before) if before is not None else views
    stream = module.open_stream(f'serve:{port}', **({} if before else {'live': True,
                                                                      'probe': True}))
    cfg = VizConfig(sink='none')
    logger = module.DashboardLogger(stream, cfg) if before else views.DashboardLogger(
        stream, cfg, series_source='envelope', probe=True,
        draw_wall_s=draw_s or views.LIVE_DRAW_WALL_S, envelope_hz=views.LIVE_SERIES_HZ,
        send_s=send_s or views.LIVE_SEND_S,
        tick_wall_s=views.LIVE_TICK_WALL_S if tick_s is None else tick_s)
    state = {'t': 0.0, 'done': False}
    samples: list[dict] = []
    result: dict = {'dashboard': str(before) if before else 'this tree'}

    def watch() -> None:
        try:
            with web_viewer(f'rerun+http://127.0.0.1:{port}/proxy', size=size) as page:
                last = None
                t0 = time.monotonic()
                by_type0 = chromium_cpu_s(page.groups['chromium'])
                while not state['done']:
                    time.sleep(2.0)
                    data, image = page.screenshot()
                    now, shown = state['t'], views.read_lag_probe(image)
                    frames_now = page.call('Runtime.evaluate', expression='window.__frames'
                                           ).get('result', {}).get('value')
                    samples.append({'sim_now_s': round(now, 3), 'shown_s': shown,
                                    'frames': frames_now, 'load': load_average(),
                                    'lag_s': None if shown is None else round(now - shown, 3)})
                    last = data
                wall = time.monotonic() - t0
                result['chromium_cpu_percent'] = {
                    k: round(100 * (v - by_type0.get(k, 0.0)) / wall, 1)
                    for k, v in chromium_cpu_s(page.groups['chromium']).items()}
                if png is not None and last is not None:
                    png.write_bytes(last)
        except Exception as exc:
            result['error'] = f'{type(exc).__name__}: {exc}'

    thread = threading.Thread(target=watch, daemon=True)
    thread.start()
    start, k, cpu = time.monotonic(), 0, time.process_time()
    while time.monotonic() - start < duration:
        chunk = synthetic_chunk(k)
        logger.telemetry(chunk)
        if before is None:
            logger.envelope(envelope_of(chunk))
        state['t'] = float(chunk[-1, 0])
        k += 1
        time.sleep(max(0.0, start + k * 0.02 - time.monotonic()))
    result['feeder_cpu_percent'] = 100 * (time.process_time() - cpu) / duration
    state['done'] = True
    thread.join(timeout=120)
    logger.close()
    lags = np.array([s['lag_s'] for s in samples if s['lag_s'] is not None])
    result['samples'] = samples
    if lags.size:
        result.update({'lag_median_s': float(np.median(lags)), 'lag_max_s': float(lags.max()),
                       'lag_last_s': float(lags[-1]), 'probes_read': int(lags.size)})
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--parts', default='logger,graph,recording,live')
    parser.add_argument('--duration', type=float, default=60.0)
    parser.add_argument('--label', default='this tree', help='names the live run')
    parser.add_argument('--figures', type=Path, help='write the screenshots here')
    parser.add_argument('--before', type=Path, help='fed: the dashboard of this checkout')
    parser.add_argument('--send-s', type=float, help='fed: series columns of this sim span')
    parser.add_argument('--draw-s', type=float, help='fed: drawn views at most this often')
    parser.add_argument('--tick-s', type=float, help='fed: one burst per this many wall s '
                        '(0: each stream on its own schedule)')
    parser.add_argument('--window', type=int, nargs=2, default=[1600, 1000])
    parser.add_argument('--viz-param', action='append', default=[], metavar='NAME:=VALUE',
                        help='live: a parameter of the viz node (repeatable)')
    parser.add_argument('--domain-id', type=int, default=77, help='live: the ROS domain')
    parser.add_argument('--frames', type=Path, help='live: keep every screenshot here')
    parser.add_argument('--every', type=float, default=2.0, help='live: seconds between '
                        'screenshots (each one makes the viewer paint a frame)')
    parser.add_argument('--profile', type=Path, help="live: the viewer page's CPU profile "
                        '(DevTools Profiler, from the first probe read to the end) to this file')
    parser.add_argument('--json', type=Path)
    args = parser.parse_args()
    parts = args.parts.split(',')
    results: dict = {}
    if 'logger' in parts:
        results['logger'] = r = logger_throughput()
        print(f"logger (FileSink): {r['samples_per_s']:.3g} samples/s on one core = "
              f"{r['realtime_factor']:.1f}x the 20 kHz stream; "
              f"{r['bytes_per_sim_s'] / 1e6:.2f} MB per sim s", flush=True)
    if 'graph' in parts:
        results['graph'] = g = graph_run(args.duration)
        print(f"graph, RTF 1, {g['duration_s']:.1f} s: viz node {g['viz_cpu_percent']:.1f} % "
              f"of one core; {g['samples_logged']} samples logged of "
              f"{g['samples_published']} published; .rrd "
              f"{g['rrd_bytes_per_sim_s'] / 1e6:.2f} MB per sim s; exit codes "
              f"{g['exit_codes']}", flush=True)
    figures = args.figures or Path(tempfile.mkdtemp())
    figures.mkdir(parents=True, exist_ok=True)
    if 'recording' in parts:
        sample = Path(__file__).resolve().parents[1] / 'recordings' / 'sample_chatter.mcap'
        results['recording'] = r = recording_screenshot(sample,
                                                        figures / 'dashboard_recording.png')
        print(f"recording in the web viewer: {r['png']}, series pixels {r['pixels']}",
              flush=True)
    if 'live' in parts:
        params = [a for p in args.viz_param for a in ('-p', p)]
        results['live'] = r = live_lag(args.duration, figures / 'dashboard_live.png',
                                       args.label, domain=args.domain_id, viz_args=params,
                                       frames=args.frames, profile=args.profile,
                                       size=tuple(args.window), every_s=args.every)
        lags = [s['lag_s'] for s in r['samples']]
        print(f"live ({args.label}), web viewer lag behind the run [s] every 2 s: {lags}; "
              f"median {r.get('lag_median_s')}, max {r.get('lag_max_s')}, last "
              f"{r.get('lag_last_s')}; RTF {r['rtf_achieved']:.3f}; load "
              f"{r['load_start']} -> {r['load_end']}; CPU % {r.get('cpu_percent')} "
              f"{r.get('chromium_cpu_percent')}, viz "
              f"{r['viz'].get('cpu_percent')}; {r.get('error', '')}", flush=True)
    if 'fed' in parts:
        results['fed'] = r = fed_lag(args.duration, figures / 'dashboard_fed.png', args.before,
                                     args.send_s, args.draw_s, tuple(args.window),
                                     tick_s=args.tick_s)
        r.update(send_s=args.send_s, draw_s=args.draw_s, window=args.window)
        lags = [s['lag_s'] for s in r['samples']]
        print(f"fed at RTF 1 ({r['dashboard']}), web viewer lag [s] every 2 s: {lags}; "
              f"median {r.get('lag_median_s')}, max {r.get('lag_max_s')}; "
              f"{r.get('chromium_cpu_percent')} feeder CPU "
              f"{r['feeder_cpu_percent']:.1f} %; {r.get('error', '')}", flush=True)
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))


if __name__ == '__main__':
    main()
