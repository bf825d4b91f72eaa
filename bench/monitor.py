"""Benchmark of the chatter monitor's core at 20 kHz telemetry: CPU per simulated second.

Not a test. For a settled, a periodic-chatter (the costly 645 Hz heavy poppet) and a
chaotic cell, a precomputed 20 kHz trajectory is pushed through
`monitor.online.OnlineMonitor` (the monitor node's core) in 20 ms blocks, as fast as
possible; the CPU time per simulated second is the share of one core the monitor needs
at RTF 1. Measured side by side in one run.

    .venv/bin/python bench/monitor.py [--duration 4]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from valve_twin.contract import OUTPUT_RATE_HZ
from valve_twin.core.flow_input import constant_flow
from valve_twin.core.model import ValveModel, lpm_to_si
from valve_twin.core.params import ValveParams
from valve_twin.integrate.session import simulate_rodas
from valve_twin.monitor.config import MonitorConfig
from valve_twin.monitor.online import OnlineMonitor
from valve_twin.monitor.online_ftle import StreamedExponent

CASES = {'settled (F0 = 30 N, 100 L/min)': ({'pretension': 30.0}, 100.0),
         'periodic 645 Hz (m = 0.0305 kg, 100 L/min)': ({'mass': 0.0305}, 100.0),
         'periodic 6.6 kHz (m = 0.0105 kg, 500 L/min)': ({'mass': 0.0105}, 500.0),
         'chaotic (F0 = 30 N, 10 L/min)': ({'pretension': 30.0}, 10.0)}
BLOCK = 400


def run_case(overrides: dict, q_lpm: float, duration: float) -> dict:
    model = ValveModel(ValveParams(**overrides))
    traj = simulate_rodas(model, constant_flow(lpm_to_si(q_lpm)), duration, rate_hz=OUTPUT_RATE_HZ)
    rows = np.column_stack([traj.t, traj.y, traj.q])
    mon = OnlineMonitor(model, MonitorConfig(), OUTPUT_RATE_HZ)
    cpu0, wall0 = time.process_time(), time.perf_counter()
    for i in range(0, rows.shape[0], BLOCK):
        mon.push(rows[i:i + BLOCK])
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    det = mon.detector
    return {'samples': int(rows.shape[0]), 'cpu_s': cpu, 'wall_s': wall,
            'core_share_at_rtf1': cpu / duration, 'samples_per_cpu_s': rows.shape[0] / cpu,
            'alarm': det.active, 'label': det.label,
            'first_alarm_s': next((e.t for e in det.events if e.active), None)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=4.0, help='simulated s per case')
    parser.add_argument('--json', type=Path)
    args = parser.parse_args()
    StreamedExponent(ValveModel()).warm_up()
    rows = {}
    for name, (overrides, q) in CASES.items():
        rows[name] = r = run_case(overrides, q, args.duration)
        print(f'{name:45} {r["core_share_at_rtf1"] * 100:5.1f} % of a core at RTF 1 '
              f'({r["samples_per_cpu_s"]:.3g} samples per CPU s; alarm {r["alarm"]}, '
              f'{r["label"]})', flush=True)
    base = rows[next(iter(CASES))]['core_share_at_rtf1']
    for name, r in rows.items():
        print(f'  ratio to the settled case: {name:45} {r["core_share_at_rtf1"] / base:.2f}')
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=2))


if __name__ == '__main__':
    main()
