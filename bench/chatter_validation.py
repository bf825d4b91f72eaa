"""Offline classification vs the online alarm on the paper's stability cells (validation).

For every cell of Tab. 1 and Tab. 2 and a few flows between them, a run from rest:
- offline: `studies.indicators.analyse_run` over a long run (Lyapunov spectrum after a
  transient, the settled / periodic / chaotic class, the dominant frequency);
  the agreement compares its final motion (a transient_chaos run ends periodic or
  settled) with the online state;
- online: the same run streamed in 20 ms blocks (the sim node's chunks) through
  `monitor.online.OnlineMonitor`, the monitor node's core: the alarm state and label at
  the end, the sim time of the first alarm.
Then flow steps from a quiet to a chattering flow measure the alarm latency (sim time
from the step to the alarm). Writes bench/results/chatter_validation.{json,md}.

    python bench/chatter_validation.py [--duration 0.4] [--quick]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from valve_twin.contract import OUTPUT_RATE_HZ
from valve_twin.core.flow_input import constant_flow, table_flow
from valve_twin.core.model import ValveModel, lpm_to_si
from valve_twin.core.params import ValveParams
from valve_twin.integrate.session import simulate_rodas
from valve_twin.monitor.config import MonitorConfig
from valve_twin.monitor.online import OnlineMonitor
from valve_twin.monitor.onset import chatter_onset
from valve_twin.studies.cases import stability_table_cells
from valve_twin.studies.indicators import analyse_run

RESULTS = Path(__file__).resolve().parent / 'results'
BLOCK = 400                      # samples per streamed block (20 ms at 20 kHz)
EXTRA = [({'mass': 0.0205}, q) for q in (25.0, 75.0, 200.0)] + \
        [({'pretension': 60.0}, q) for q in (25.0, 75.0, 200.0)]
STEPS = [({'pretension': 30.0}, 100.0, 50.0), ({'mass': 0.0205}, 10.0, 100.0),
         ({'pretension': 90.0}, 500.0, 50.0), ({'mass': 0.0305}, 10.0, 500.0),
         ({'pretension': 60.0}, 500.0, 10.0)]


def stream(model: ValveModel, spec, duration: float):
    traj = simulate_rodas(model, spec, duration, rate_hz=OUTPUT_RATE_HZ)
    mon = OnlineMonitor(model, MonitorConfig(), OUTPUT_RATE_HZ)
    rows = np.column_stack([traj.t, traj.y, traj.q])
    for i in range(0, rows.shape[0], BLOCK):
        mon.push(rows[i:i + BLOCK])
    return mon, traj


def cell_row(table, overrides, q, paper, duration) -> dict:
    model = ValveModel(ValveParams(**overrides))
    spec = constant_flow(lpm_to_si(q))
    t0 = time.perf_counter()
    rep = analyse_run(model, spec, duration, t_transient=duration / 2)
    wall_offline = time.perf_counter() - t0
    mon, _ = stream(model, spec, duration)
    det = mon.detector
    raised = [e.t for e in det.events if e.active]
    offline_chatter = rep.motion in ('periodic', 'chaotic')
    online_label = det.label if det.active else 'none'
    offline_label = rep.motion if offline_chatter else 'none'
    key, value = next(iter(overrides.items()))
    return {'table': table, key: value, 'q_lpm': q, 'paper_class': paper,
            'offline_class': rep.cls, 'offline_motion': rep.motion,
            'exponents': [float(v) for v in rep.exponents],
            'lambda_1_per_cycle': rep.lambda_1_per_cycle, 'sali_final': rep.sali_final,
            'dominant_hz_offline': rep.dominant_hz, 'amplitude_of_stroke': rep.amplitude,
            'online_alarm': det.active, 'online_label': online_label,
            'first_alarm_s': raised[0] if raised else None, 'alarm_changes': len(det.events),
            'dominant_hz_online': det.last.dominant_hz if det.last else None,
            'agree_alarm': bool(offline_chatter == det.active),
            'agree_label': bool(offline_label == online_label),
            'wall_offline_s': wall_offline}


def latency_row(overrides, q_from, q_to, t_step=0.15, duration=0.3) -> dict:
    model = ValveModel(ValveParams(**overrides))
    spec = table_flow([0.0, t_step], [lpm_to_si(q_from), lpm_to_si(q_to)], hold=True)
    mon, traj = stream(model, spec, duration)
    raised = [e.t for e in mon.detector.events if e.active]
    before = [t for t in raised if t < t_step]
    after = [t for t in raised if t >= t_step]
    stroke = model.params.lift_max - model.params.lift_min
    cfg = MonitorConfig()
    onset = chatter_onset(traj.t, traj.x, stroke, t_step, cfg.amplitude_on, cfg.highpass_hz)
    return {**overrides, 'q_from_lpm': q_from, 'q_to_lpm': q_to, 't_step_s': t_step,
            'false_alarms_before_step': len(before),
            'from_step_s': (after[0] - t_step) if after else None,
            'onset_s': onset,
            'latency_s': (after[0] - onset) if after and onset is not None else None}


def _dash_nan(line: str) -> str:
    """'| nan |' cells (also adjacent ones) as '| – |'."""
    while '| nan |' in line:
        line = line.replace('| nan |', '| – |')
    return line


def markdown(rows: list[dict], steps: list[dict]) -> str:
    head = ('| cell | Q [L/min] | paper | offline class | lambda_1 [1/s] | lambda_1 T | '
            'f offline [Hz] | online alarm | online label | f online [Hz] | first alarm '
            '[ms] | agree |\n|---|---|---|---|---|---|---|---|---|---|---|---|')
    lines = [head]
    for r in rows:
        name = f"m = {r['mass']:g} kg" if 'mass' in r else f"F0 = {r['pretension']:g} N"
        f_off = r['dominant_hz_offline']
        f_on = r['dominant_hz_online']
        first = r['first_alarm_s']
        lines.append(
            f"| T{r['table']} {name} | {r['q_lpm']:g} | {r['paper_class']} | "
            f"{r['offline_class']} | {r['exponents'][0]:.4g} | "
            f"{r['lambda_1_per_cycle']:.3g} | {f_off:.0f} | {r['online_alarm']} | "
            f"{r['online_label']} | {f_on:.0f} | "
            f"{'' if first is None else f'{first * 1e3:.0f}'} | "
            f"{'yes' if r['agree_alarm'] and r['agree_label'] else 'NO'} |")
    lines = [_dash_nan(line) for line in lines]
    lines += ['', '| parameters | step [L/min] | false alarms before | alarm after the step '
              '[ms] | chatter onset after the step [ms] | alarm latency from onset [ms] |',
              '|---|---|---|---|---|---|']

    def ms(value):
        return '–' if value is None else f'{value * 1e3:.1f}'

    for s in steps:
        params = ', '.join(f'{k} = {v:g}' for k, v in s.items()
                           if k in ('mass', 'pretension'))
        onset = None if s['onset_s'] is None else s['onset_s'] - s['t_step_s']
        lines.append(f"| {params} | {s['q_from_lpm']:g} -> {s['q_to_lpm']:g} | "
                     f"{s['false_alarms_before_step']} | "
                     f"{'no alarm' if s['from_step_s'] is None else ms(s['from_step_s'])} | "
                     f"{ms(onset)} | {ms(s['latency_s'])} |")
    return '\n'.join(lines) + '\n'


DOCS = Path(__file__).resolve().parents[1] / 'docs' / 'indicators.md'


def update_docs(cells: str, steps: str) -> None:
    """Replace the tables between the <!-- validation:NAME --> markers of the docs."""
    text = DOCS.read_text()
    for name, body in (('cells', cells), ('steps', steps)):
        start, end = f'<!-- validation:{name} -->\n', f'\n<!-- /validation:{name} -->'
        i, j = text.index(start) + len(start), text.index(end)
        text = text[:i] + body.strip() + text[j:]
    DOCS.write_text(text)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=0.4)
    parser.add_argument('--quick', action='store_true', help='4 cells only')
    parser.add_argument('--update-docs', action='store_true',
                        help='write the tables into docs/indicators.md (between its markers)')
    args = parser.parse_args()
    cells = [(c.table, c.overrides, c.q_lpm, c.paper_class) for c in stability_table_cells()]
    cells += [(1 if 'mass' in o else 2, o, q, 'between cells') for o, q in EXTRA]
    if args.quick:
        cells = cells[9:11] + cells[20:22]
    rows = [cell_row(*c, args.duration) for c in tqdm(cells, desc='cells', unit='cell')]
    steps = [latency_row(*s) for s in tqdm(STEPS, desc='flow steps', unit='step')]
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / 'chatter_validation.json').write_text(
        json.dumps({'duration_s': args.duration, 'cells': rows, 'steps': steps}, indent=1))
    table = markdown(rows, steps)
    (RESULTS / 'chatter_validation.md').write_text(table)
    print(table)
    if args.update_docs:
        update_docs(*table.split('\n\n'))
    agree = sum(r['agree_alarm'] and r['agree_label'] for r in rows)
    print(f'agreement offline vs online: {agree}/{len(rows)}')


if __name__ == '__main__':
    main()
