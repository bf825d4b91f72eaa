"""Benchmark of the Rerun logging: throughput of the dashboard logger, the viz node's CPU.

Not a test: one run of each part on this machine.

1. logger: DashboardLogger writing 20 kHz telemetry blocks (400 samples per 20 ms chunk;
   x, v, p, Q with send_columns, the phase portrait every 50 ms, the spectrum every
   100 ms) to a FileSink, as fast as it goes: samples/s on one core, bytes per sim s.
2. graph: `valve-twin up --rerun save:...` at RTF 1 (baseline valve, dyno sine, 20 kHz)
   for --duration s: the viz node's CPU share of one core (from its first block), samples
   logged vs published, the .rrd's bytes per simulated second.

    .venv/bin/python bench/viz.py [--duration 60] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np


def logger_throughput(seconds_sim: float = 20.0) -> dict:
    from valve_twin.io.rerun_views import DashboardLogger, open_stream
    n = 400
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / 'bench.rrd'
        logger = DashboardLogger(open_stream(f'save:{path}'))
        start = time.process_time()
        for k in range(int(seconds_sim / 0.02)):
            t = k * 0.02 + np.arange(n) / 20000.0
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=60.0)
    parser.add_argument('--json', type=Path)
    args = parser.parse_args()
    results = {'logger': logger_throughput()}
    r = results['logger']
    print(f"logger (FileSink): {r['samples_per_s']:.3g} samples/s on one core = "
          f"{r['realtime_factor']:.1f}x the 20 kHz stream; {r['bytes_per_sim_s'] / 1e6:.2f} MB "
          f"per sim s", flush=True)
    results['graph'] = g = graph_run(args.duration)
    print(f"graph, RTF 1, {g['duration_s']:.1f} s: viz node {g['viz_cpu_percent']:.1f} % of one "
          f"core; {g['samples_logged']} samples logged of {g['samples_published']} published; "
          f".rrd {g['rrd_bytes_per_sim_s'] / 1e6:.2f} MB per sim s; exit codes "
          f"{g['exit_codes']}", flush=True)
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))


if __name__ == '__main__':
    main()
