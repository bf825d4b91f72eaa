"""Benchmark of the ROS graph (`valve-twin up`) as a user runs it: lock, loss, lag, CPU, alarms.

Not a test: one run of each scenario on this machine, printed side by side. Every
scenario runs the graph at RTF 1 (sim, dyno, monitor as processes over DDS):

- the baseline valve driven by the dyno's default 8 Hz sine (0-100 L/min): it does not
  chatter, so any alarm is a false alarm on the live input as it really arrives;
- the heavy poppet (m = 0.0205 kg) seated, stepped from 0 to 100 L/min: it opens into
  full-stroke chatter (from an open valve at 10 L/min the same step pins it); the alarm
  latency from the step, live against the same profile streamed offline through the
  monitor's core (`monitor.online.OnlineMonitor`, estimates inline);
- the periodic chatter of m = 0.0305 kg at 100 L/min (645 Hz) and the chaotic chatter of
  F_0 = 30 N at 10 L/min (2.1-2.9 kHz), where the exponent estimates run.

Reported per scenario: the sim's achieved RTF and overruns, the telemetry the observer
received and lost, the monitor's own counts (samples received, lost, analysed, skipped;
exponent windows estimated and skipped) and its lag behind the sim's clock lock (p50,
p99, max, measured in the monitor after each block), CPU per process while the graph
ran (from its first telemetry to the stop: start-up and compile left out), alarms.
`--fast` adds the as-fast-as-possible runs with the bare integrator's RTF for the ratio.

    .venv/bin/python bench/graph.py [--duration 60] [--fast] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from valve_twin.contract import OUTPUT_RATE_HZ
from valve_twin.core.flow_input import constant_flow, table_flow
from valve_twin.core.model import ValveModel
from valve_twin.core.params import ValveParams
from valve_twin.core.profiles import build_profile
from valve_twin.integrate.session import simulate_rodas, warm_up
from valve_twin.monitor.config import MonitorConfig
from valve_twin.monitor.online import OnlineMonitor
from valve_twin.nodes.graph_launcher import GraphOptions, launch_graph

LPM = 1.0 / 60000.0
T_STEP = 2.0                     # [s] sim time of the heavy poppet's flow step
SCENARIOS = {
    'baseline, dyno sine (no chatter)': dict(
        model={}, dyno=[], flow=build_profile('sine', amplitude=50 * LPM, frequency=8.0,
                                              offset=50 * LPM)),
    'm=0.0205 step 0->100 L/min': dict(
        model={'mass': 0.0205},
        dyno=['-p', 'profile:=step', '-p', 'q0:=0.0', '-p', f'q1:={100 * LPM}',
              '-p', f't_step:={T_STEP}'],
        flow=table_flow([0.0, T_STEP], [0.0, 100 * LPM], hold=True), step=T_STEP),
    'm=0.0305 @ 100 L/min (645 Hz)': dict(
        model={'mass': 0.0305}, dyno=['-p', 'profile:=constant', '-p', f'q:={100 * LPM}'],
        flow=constant_flow(100 * LPM)),
    'F0=30 N @ 10 L/min (chaotic)': dict(
        model={'pretension': 30.0}, dyno=['-p', 'profile:=constant', '-p', f'q:={10 * LPM}'],
        flow=constant_flow(10 * LPM)),
}


def _model_args(model: dict) -> list[str]:
    return [a for k, v in model.items() for a in ('-p', f'{k}:={v}')]


def offline_first_alarm(model_overrides: dict, flow, after: float, duration: float):
    """Sim time of the first alarm after `after` [s], the run streamed in 20 ms blocks."""
    model = ValveModel(ValveParams().replace(**model_overrides))
    traj = simulate_rodas(model, flow, duration, rate_hz=OUTPUT_RATE_HZ)
    rows = np.column_stack([traj.t, traj.y, traj.q])
    mon = OnlineMonitor(model, MonitorConfig(), OUTPUT_RATE_HZ)
    for i in range(0, rows.shape[0], 400):
        for event in mon.push(rows[i:i + 400]):
            if event.active and event.t > after:
                return event.t
    return None


def _f(values: dict, key: str) -> float:
    try:
        return float(values.get(key, 'nan'))
    except ValueError:
        return math.nan


def run(name: str, sc: dict, rtf: float, duration: float) -> dict:
    args = _model_args(sc['model'])
    summary = launch_graph(GraphOptions(
        duration=duration, sim_args=args + ['-p', f'real_time_factor:={rtf}'],
        dyno_args=sc['dyno'], monitor_args=args, domain_id=77))
    mon = summary['monitor']
    row = {'scenario': name, 'rtf_set': rtf, **summary,
           'cpu_percent': summary['cpu_percent_running'],     # from the first telemetry on
           'monitor_counts': {k: _f(mon, k) for k in (
               'samples_received', 'samples_lost', 'samples_analysed', 'samples_skipped',
               'exponent_estimates', 'exponent_windows_skipped', 'exponent_cpu_s',
               'lag_ms_p50', 'lag_ms_p99', 'lag_ms_max')}}
    if 'step' in sc and rtf > 0:
        live = next((a['sim_time_s'] for a in summary['alarms']
                     if a['active'] and a['sim_time_s'] > sc['step']), None)
        offline = offline_first_alarm(sc['model'], sc['flow'], sc['step'], sc['step'] + 0.5)
        row['alarm_latency_ms'] = {
            'live': None if live is None else (live - sc['step']) * 1e3,
            'offline': None if offline is None else (offline - sc['step']) * 1e3}
    if rtf == 0.0:
        model = ValveModel(ValveParams().replace(**sc['model']))
        row['bare_rtf'] = simulate_rodas(model, sc['flow'], summary['sim_time_s']).rtf
    return row


def describe(row: dict) -> str:
    c, lat = row['monitor_counts'], row['latency_ms'] or {}
    cpu = row['cpu_percent']
    text = (f'{row["scenario"]:34} RTF set {row["rtf_set"]:g}: achieved '
            f'{row["rtf_achieved"]:.4f} over {row["duration_s"]:.1f} s, overruns '
            f'{row["overruns"]}; observer got {row["samples_received"]} of '
            f'{row["samples_published"]} (lost {row["samples_lost"]}), latency p99 '
            f'{lat.get("p99", math.nan):.1f} ms; monitor received {c["samples_received"]:.0f}, '
            f'lost {c["samples_lost"]:.0f}, analysed {c["samples_analysed"]:.0f}, skipped '
            f'{c["samples_skipped"]:.0f}; lag p50 {c["lag_ms_p50"]:.1f} / p99 '
            f'{c["lag_ms_p99"]:.1f} / max {c["lag_ms_max"]:.1f} ms; exponents '
            f'{c["exponent_estimates"]:.0f} estimated, {c["exponent_windows_skipped"]:.0f} '
            f'windows skipped, {c["exponent_cpu_s"]:.2f} CPU s; CPU % sim '
            f'{cpu.get("sim", math.nan):.0f} dyno {cpu.get("dyno", math.nan):.0f} monitor '
            f'{cpu.get("monitor", math.nan):.0f}; alarms raised '
            f'{sum(a["active"] for a in row["alarms"])}, label {row["monitor"].get("label")}')
    if 'alarm_latency_ms' in row:
        la = row['alarm_latency_ms']
        text += f'; alarm latency live {la["live"]} ms, offline {la["offline"]} ms'
    if 'bare_rtf' in row:
        text += (f'; bare integrator RTF {row["bare_rtf"]:.3g} (ratio '
                 f'{row["bare_rtf"] / row["rtf_achieved"]:.2f})')
    return text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=60.0, help='RTF-1 runs [s wall]')
    parser.add_argument('--fast', action='store_true', help='add as-fast-as-possible runs')
    parser.add_argument('--fast-duration', type=float, default=10.0, help='fast runs [s]')
    parser.add_argument('--only', help='run only scenarios whose name contains this')
    parser.add_argument('--json', type=Path)
    args = parser.parse_args()
    warm_up()
    rows = []
    for name, sc in SCENARIOS.items():
        if args.only and args.only not in name:
            continue
        runs = [(1.0, args.duration)] + ([(0.0, args.fast_duration)] if args.fast else [])
        for rtf, duration in runs:
            rows.append(run(name, sc, rtf, duration))
            print(describe(rows[-1]), flush=True)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=2, default=str))


if __name__ == '__main__':
    main()
