"""Benchmark of the ROS graph (`valve-twin up`): real-time lock, telemetry loss, latency, CPU.

Not a test: one run of each scenario on this machine, printed side by side. Scenarios:
the baseline valve driven by the dyno's 8 Hz sine (0-100 L/min), the chattering heavy
poppet (m = 0.0305 kg at a constant 100 L/min) and the chaotic pretension chatter
(F_0 = 30 N at 10 L/min), each at RTF 1 and as fast as possible, with the monitor node
(CPU over each process's life, start-up included; its alarms and label).
The bare integrator's RTF on the same scenario is measured in this process for the ratio.

    .venv/bin/python bench/graph.py [--duration 60] [--fast-duration 10]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from valve_twin.core.flow_input import constant_flow
from valve_twin.core.model import ValveModel
from valve_twin.core.params import ValveParams
from valve_twin.core.profiles import build_profile
from valve_twin.integrate.session import simulate_rodas, warm_up
from valve_twin.nodes.graph_launcher import GraphOptions, launch_graph

Q100 = 100.0 / 60000.0
SCENARIOS = {
    'baseline, dyno sine': dict(sim=[], dyno=[],
                                model={}, flow=build_profile('sine', amplitude=Q100 / 2,
                                                             frequency=8.0, offset=Q100 / 2)),
    'chatter m=0.0305 @ 100 L/min': dict(sim=['-p', 'mass:=0.0305'],
                                         dyno=['-p', 'profile:=constant', '-p', f'q:={Q100}'],
                                         model={'mass': 0.0305}, flow=constant_flow(Q100)),
    'chatter F0=30 N @ 10 L/min': dict(sim=['-p', 'pretension:=30.0'],
                                       dyno=['-p', 'profile:=constant', '-p', f'q:={Q100 / 10}'],
                                       model={'pretension': 30.0},
                                       flow=constant_flow(Q100 / 10)),
}


def bare_rtf(model_overrides: dict, flow, duration: float) -> float:
    model = ValveModel(ValveParams().replace(**model_overrides))
    return simulate_rodas(model, flow, duration).rtf


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=60.0, help='RTF-1 runs [s]')
    parser.add_argument('--fast-duration', type=float, default=10.0, help='fast runs [s]')
    parser.add_argument('--json', type=Path)
    args = parser.parse_args()
    warm_up()
    rows = []
    for name, sc in SCENARIOS.items():
        for rtf, duration in ((1.0, args.duration), (0.0, args.fast_duration)):
            summary = launch_graph(GraphOptions(
                duration=duration, sim_args=sc['sim'] + ['-p', f'real_time_factor:={rtf}'],
                dyno_args=sc['dyno'], monitor_args=sc['sim'], domain_id=77))
            wall = summary['duration_s']
            row = {'scenario': name, 'rtf_set': rtf, **summary,
                   'samples_per_s': summary['samples_received'] / wall,
                   'cpu_percent': {k: 100 * v / wall for k, v in summary['cpu_s'].items()}}
            if rtf == 0.0:
                row['bare_rtf'] = bare_rtf(sc['model'], sc['flow'], summary['sim_time_s'])
            rows.append(row)
            lat = summary['latency_ms'] or {'p50': float('nan'), 'p99': float('nan')}
            extra = (f' bare integrator RTF {row["bare_rtf"]:.3g} '
                     f'(ratio {row["bare_rtf"] / summary["rtf_achieved"]:.2f})'
                     if rtf == 0.0 else '')
            print(f'{name:30} RTF set {rtf:g}: achieved {summary["rtf_achieved"]:.4f} over '
                  f'{wall:.1f} s wall, {row["samples_per_s"]:.0f} samples/s received, '
                  f'lost {summary["samples_lost"]}, gaps {summary["telemetry_gaps"]}, '
                  f'overruns {summary["overruns"]}, latency p50 {lat["p50"]:.2f} ms '
                  f'p99 {lat["p99"]:.2f} ms, CPU sim {row["cpu_percent"]["sim"]:.0f} % '
                  f'dyno {row["cpu_percent"]["dyno"]:.0f} % monitor '
                  f'{row["cpu_percent"]["monitor"]:.0f} %; alarms '
                  f'{[(a["active"], round(a["sim_time_s"] or 0.0, 3)) for a in summary["alarms"]]}'
                  ' '
                  f'label {summary["monitor"].get("label")}{extra}', flush=True)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=2, default=str))


if __name__ == '__main__':
    main()
