"""Benchmark of the Rerun viewer's memory on a long run, with the dashboard's defaults.

Not a test: one run on this machine. A run of the baseline valve under the dyno's 8 Hz
sine (0-100 L/min, 20 kHz samples) is logged with the viz node's settings (VizConfig: the
min/max overview at overview_hz, the full-rate recent window) and, side by side, at every
sample (overview_hz = 0).

native (default): the viewer the `spawn` sink starts (`rerun --bind 127.0.0.1
--memory-limit 1GiB`), here with `--headless` (Mesa lavapipe: apt-get install
mesa-vulkan-drivers libvulkan1), receives the run as it is logged; its proportional set
size (PSS) is sampled every 5 s while and after logging.
web (--web): the run saved as .rrd, served by `rerun --serve-web --bind 127.0.0.1
--server-memory-limit 1GiB`, opened in headless Chromium; the PSS of the server and of
Chromium's processes until it stops growing (or --settle-s passes).

    .venv/bin/python bench/viewer_memory.py [--minutes 10] [--full-rate-minutes 10] [--web]
                                            [--json bench/results/viewer_memory.json]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import urllib.parse
from pathlib import Path

import numpy as np
import psutil

from valve_twin.contract import OUTPUT_RATE_HZ

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'tests'))
from devtools import free_port, wait_for_port  # noqa: E402  (the tests' helpers)

VENV_BIN = Path(sys.executable).parent


def _pss_mib(proc: subprocess.Popen) -> float:
    """PSS of a process and all its descendants [MiB] (shared pages counted once)."""
    try:
        root = psutil.Process(proc.pid)
        members = [root, *root.children(recursive=True)]
    except psutil.NoSuchProcess:
        return 0.0
    total = 0
    for p in members:
        try:
            total += p.memory_full_info().pss
        except (psutil.NoSuchProcess, psutil.AccessDenied):
            pass
    return total / 2**20


def _stop_group(proc: subprocess.Popen) -> None:
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
            proc.wait(timeout=10)
            return
        except ProcessLookupError:
            return
        except subprocess.TimeoutExpired:
            continue


def write_run(sink: str, minutes: float, overview_hz: float | None, on_chunk=None) -> dict:
    """Simulate the run and log it to the sink; returns samples and seconds."""
    from valve_twin.core.flow_input import sine_flow
    from valve_twin.core.model import LPM, ValveModel
    from valve_twin.integrate.session import ValveSession, advance, warm_up
    from valve_twin.io.log_config import VizConfig
    from valve_twin.io.rerun_views import DashboardLogger, open_stream
    warm_up()
    config = VizConfig(sink='none') if overview_hz is None else VizConfig(
        sink='none', overview_hz=overview_hz)
    session = ValveSession(ValveModel(), sine_flow(50 * LPM, 8.0, 50 * LPM),
                           rate_hz=OUTPUT_RATE_HZ)
    logger = DashboardLogger(open_stream(sink), config)
    t0 = time.perf_counter()
    chunk_s = 0.02
    for k in range(int(round(minutes * 60 / chunk_s))):
        chunk = advance(session, (k + 1) * chunk_s, throw=True)
        logger.telemetry(np.column_stack([chunk.t, chunk.y, chunk.q]))
        if on_chunk is not None and k % 250 == 0:
            on_chunk(chunk.t[-1])
    logger.close(timeout_s=120.0)
    return {'minutes': minutes, 'overview_hz': config.overview_hz,
            'recent_window_s': config.recent_window, 'samples': logger.samples,
            'write_s': round(time.perf_counter() - t0, 1)}


def native_viewer_memory(minutes: float, overview_hz: float | None, limit: str,
                         settle_s: float) -> dict:
    """Stream the run into a headless native viewer (as `spawn` does); PSS [MiB]."""
    from valve_twin.io.rerun_views import viewer_command
    port = free_port()
    viewer = subprocess.Popen(viewer_command(port, limit) + ['--headless'],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True)
    trace = []
    start = time.monotonic()
    last = [start]

    def sample(t_sim=None):
        now = time.monotonic()
        if now - last[0] >= 5.0 or t_sim is None:
            last[0] = now
            trace.append((round(now - start), None if t_sim is None else round(t_sim),
                          round(_pss_mib(viewer))))
            print(f'  {trace[-1][0]:4d} s wall, sim {trace[-1][1]} s: viewer '
                  f'{trace[-1][2]} MiB', flush=True)
    try:
        wait_for_port(port)
        run = write_run(f'connect:rerun+http://127.0.0.1:{port}/proxy', minutes, overview_hz,
                        sample)
        done = time.monotonic()
        while time.monotonic() - done < settle_s:
            time.sleep(5)
            sample()
            tail = [r[2] for r in trace[-4:]]
            if len(tail) == 4 and max(tail) - min(tail) < 0.02 * tail[-1]:
                break
        if viewer.poll() is not None:
            raise RuntimeError(f'the viewer exited with {viewer.returncode}')
    finally:
        _stop_group(viewer)
    run.update(viewer_mib_peak=max(r[2] for r in trace), viewer_mib_last=trace[-1][2],
               trace=trace)
    return run


def viewer_memory(rrd: Path, limit: str, settle_s: float, profile: Path) -> dict:
    """Serve rrd to headless Chromium; PSS of server and browser [MiB] until it settles."""
    chromium = shutil.which('chromium') or shutil.which('chromium-browser')
    if chromium is None:
        raise SystemExit('Chromium is needed (apt-get install chromium)')
    web, grpc = free_port(), free_port()
    server = subprocess.Popen([str(VENV_BIN / 'rerun'), '--serve-web', '--bind', '127.0.0.1',
                               '--web-viewer-port', str(web), '--port', str(grpc),
                               '--server-memory-limit', limit, str(rrd)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True)
    browser = None
    trace = []
    try:
        wait_for_port(web)
        source = urllib.parse.quote(f'rerun+http://127.0.0.1:{grpc}/proxy', safe='')
        browser = subprocess.Popen(
            [chromium, '--headless', '--no-sandbox', '--disable-gpu', '--no-first-run',
             '--disable-background-networking', '--disable-component-update',
             f'--user-data-dir={profile}', '--window-size=1600,1000',
             f'http://127.0.0.1:{web}/?url={source}'],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        start = time.monotonic()
        while time.monotonic() - start < settle_s:
            time.sleep(5)
            trace.append((round(time.monotonic() - start), round(_pss_mib(server)),
                          round(_pss_mib(browser))))
            print(f'  {trace[-1][0]:4d} s: server {trace[-1][1]} MiB, '
                  f'Chromium {trace[-1][2]} MiB', flush=True)
            if len(trace) >= 6 and max(r[2] for r in trace[-6:]) - min(
                    r[2] for r in trace[-6:]) < 0.02 * trace[-1][2]:
                break                          # 30 s within 2 %: settled
    finally:
        for proc in (browser, server):
            if proc is not None:
                _stop_group(proc)
    return {'server_mib_peak': max(r[1] for r in trace),
            'chromium_mib_peak': max(r[2] for r in trace),
            'chromium_mib_last': trace[-1][2], 'seconds_watched': trace[-1][0],
            'settled': trace[-1][0] < settle_s - 5, 'trace': trace}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--minutes', type=float, default=10.0)
    parser.add_argument('--full-rate-minutes', type=float, default=10.0)
    parser.add_argument('--limit', default='1GiB', help="the viewer's/server's memory limit")
    parser.add_argument('--settle-s', type=float, default=60.0)
    parser.add_argument('--web', action='store_true', help='the web viewer in Chromium')
    parser.add_argument('--json', metavar='FILE')
    args = parser.parse_args()
    if not args.web:
        native(args)
    else:
        web(args)


def native(args) -> None:
    results = {}
    for name, minutes, hz in (('defaults', args.minutes, None),
                              ('every_sample', args.full_rate_minutes, 0.0)):
        if minutes <= 0:
            continue
        print(f'{name}: {minutes:g} min of 20 kHz telemetry into a headless viewer '
              f'(--memory-limit {args.limit}) ...', flush=True)
        results[name] = native_viewer_memory(minutes, hz, args.limit, args.settle_s)
    print(f'\nnative viewer memory (PSS, MiB), --memory-limit {args.limit}:')
    for name, r in results.items():
        print(f'  {name:13s} {r["minutes"]:5g} min  {r["samples"]:>10d} samples  '
              f'logged in {r["write_s"]:6.1f} s  viewer peak {r["viewer_mib_peak"]:6d}  '
              f'last {r["viewer_mib_last"]:6d}')
    d = results['defaults']
    print(f'  target: {args.minutes:g} min under 1 GiB with the defaults: '
          f'{"met" if d["viewer_mib_peak"] < 1024 else "NOT met"} ({d["viewer_mib_peak"]} MiB)')
    if args.json:
        Path(args.json).write_text(json.dumps({'native': results}, indent=1) + '\n')


def web(args) -> None:
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, minutes, hz in (('defaults', args.minutes, None),
                                  ('every_sample', args.full_rate_minutes, 0.0)):
            rrd = Path(tmp) / f'{name}.rrd'
            print(f'{name}: logging {minutes:g} min of 20 kHz telemetry ...', flush=True)
            run = write_run(f'save:{rrd}', minutes, hz)
            run['rrd_mb'] = round(rrd.stat().st_size / 1e6, 1)
            print(f'  {run}', flush=True)
            run.update(viewer_memory(rrd, args.limit, args.settle_s, Path(tmp) / name))
            results[name] = run
            rrd.unlink()
    d, f = results['defaults'], results['every_sample']
    print('\nviewer memory, web viewer in headless Chromium (PSS, MiB):')
    for name, r in results.items():
        print(f'  {name:13s} {r["minutes"]:5g} min  {r["samples"]:>10d} samples  '
              f'rrd {r["rrd_mb"]:7.1f} MB  server {r["server_mib_peak"]:6d}  '
              f'Chromium {r["chromium_mib_peak"]:6d} (settled: {r["settled"]})')
    per_min = (f['chromium_mib_peak'] / f['minutes'], d['chromium_mib_peak'] / d['minutes'])
    print(f'  Chromium per simulated minute: every sample {per_min[0]:.0f} MiB, defaults '
          f'{per_min[1]:.0f} MiB (ratio {per_min[0] / per_min[1]:.1f})')
    print(f'  target: {args.minutes:g} min under 1 GiB with the defaults: '
          f'{"met" if d["chromium_mib_peak"] + d["server_mib_peak"] < 1024 else "NOT met"} '
          f'(Chromium + server = {d["chromium_mib_peak"] + d["server_mib_peak"]} MiB)')
    if args.json:
        Path(args.json).write_text(json.dumps({'web': results}, indent=1) + '\n')


if __name__ == '__main__':
    main()
