"""Benchmark of the tracker (`valve_twin.calibrate.tracking`): detection delay and false
alarms per kind of valve change, over noise seeds.

Not a test. Each rig is the default synthetic profile twice (0.8 s: rest, a step into
chatter, ramps, holds, low and high flows), the heavy poppet measured by the default
sensors (pressure 20 kHz, 5 kHz transducer, 0.1 % noise, 2 kPa offset, 1 kPa/s drift;
flow 1 kHz; lift 20 kHz). The valve is the calibrated one up to 0.4 s and then, for a
drift kind, changed (`calibrate.drift_rig`); the tracker learns over the first 0.2 s.
Per kind and seed: the alarm time, the delay from the change, and whether an alarm came
before the change (a false alarm); for the true valve any alarm is false. Also the CPU
the tracker spent per second of recording.

    .venv/bin/python bench/tracker.py [--seeds 10] [--workers 2] [--no-lift]
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
import json
import os
from pathlib import Path
import time

import numpy as np

from valve_twin.calibrate.drift_rig import make_drift_rig, repeated_profile
from valve_twin.calibrate.synthetic_rig import HEAVY_POPPET
from valve_twin.calibrate.tracking import track_rig
from valve_twin.core.params import ValveParams

TRUE = ValveParams().replace(mass=HEAVY_POPPET)
T_CHANGE, DURATION = 0.4, 0.8
KINDS = {
    'true valve': {},
    'pretension -10 %': {'pretension': TRUE.pretension * 0.9},
    'pretension -20 %': {'pretension': TRUE.pretension * 0.8},
    'bleed area +20 %': {'bleed_area': TRUE.bleed_area * 1.2},
    'bleed area +60 %': {'bleed_area': TRUE.bleed_area * 1.6},
    'bleed area +200 %': {'bleed_area': TRUE.bleed_area * 3.0},
    'compressibility +30 %': {'compressibility': TRUE.compressibility * 1.3},
}
RESULTS = Path(__file__).parent / 'results'


def one(job: tuple[str, int, bool]) -> dict:
    kind, seed, lift = job
    rig = make_drift_rig(TRUE, TRUE.replace(**KINDS[kind]), T_CHANGE, repeated_profile(2),
                         DURATION, sensors=None if lift else {'x': None},
                         seed=seed).rig_data()
    cpu0 = time.process_time()
    res = track_rig(rig, TRUE)
    cpu = time.process_time() - cpu0
    raised = [t for t, on in res.changes if on]
    drifted = bool(KINDS[kind])
    false_alarm = any(t <= T_CHANGE for t in raised) if drifted else bool(raised)
    detected = drifted and any(t > T_CHANGE for t in raised)
    delay = min(t for t in raised if t > T_CHANGE) - T_CHANGE if detected else None
    return {'kind': kind, 'seed': seed, 'lift': lift, 'alarm_time_s': res.alarm_time,
            'false_alarm': false_alarm, 'detected': detected, 'delay_s': delay,
            'cusum_max': float(res.cusum.max()),
            'compared': int((res.status == 'compared').sum()),
            'windows': int(res.status.size), 'cpu_s_per_s': cpu / rig.duration}


def summarise(rows: list[dict]) -> dict:
    out = {}
    for kind in KINDS:
        mine = [r for r in rows if r['kind'] == kind]
        if not mine:
            continue
        delays = [r['delay_s'] for r in mine if r['delay_s'] is not None]
        out[kind] = {
            'runs': len(mine), 'false_alarms': sum(r['false_alarm'] for r in mine),
            'detected': sum(r['detected'] for r in mine) if KINDS[kind] else None,
            'delay_s_median': float(np.median(delays)) if delays else None,
            'delay_s_max': float(max(delays)) if delays else None,
            'cusum_max_median': float(np.median([r['cusum_max'] for r in mine])),
            'cpu_s_per_s_median': float(np.median([r['cpu_s_per_s'] for r in mine]))}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seeds', type=int, default=10)
    parser.add_argument('--workers', type=int, default=min(2, os.cpu_count() or 1))
    parser.add_argument('--no-lift', action='store_true',
                        help='the rig measures no lift: the tracker has the pressure alone')
    parser.add_argument('--name', default=None, help='results/NAME.json and .txt (default '
                        'tracker, or tracker_no_lift with --no-lift)')
    args = parser.parse_args()
    name = args.name or ('tracker_no_lift' if args.no_lift else 'tracker')
    jobs = [(kind, seed, not args.no_lift) for kind in KINDS for seed in range(args.seeds)]
    wall0 = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(one, jobs))
    summary = summarise(rows)
    lines = [f'tracker: {args.seeds} seeds per kind, change at {T_CHANGE} s of {DURATION} s, '
             f'learning 0.2 s, 10 ms windows, {"no lift" if args.no_lift else "lift measured"} '
             f'({time.perf_counter() - wall0:.0f} s wall)',
             f'{"kind":24} {"false alarms":>12} {"detected":>9} {"delay median":>13} '
             f'{"delay max":>10} {"CUSUM max (median)":>19} {"CPU s/s":>8}']
    for kind, s in summary.items():
        det = '-' if s['detected'] is None else f'{s["detected"]}/{s["runs"]}'
        med = '-' if s['delay_s_median'] is None else f'{s["delay_s_median"] * 1e3:.0f} ms'
        top = '-' if s['delay_s_max'] is None else f'{s["delay_s_max"] * 1e3:.0f} ms'
        lines.append(f'{kind:24} {s["false_alarms"]:>9}/{s["runs"]:<2} {det:>9} {med:>13} '
                     f'{top:>10} {s["cusum_max_median"]:>19.1f} '
                     f'{s["cpu_s_per_s_median"]:>8.2f}')
    text = '\n'.join(lines)
    print(text)
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / f'{name}.txt').write_text(text + '\n')
    (RESULTS / f'{name}.json').write_text(json.dumps(
        {'seeds': args.seeds, 'lift': not args.no_lift, 't_change_s': T_CHANGE,
         'duration_s': DURATION,
         'summary': summary, 'runs': rows}, indent=2) + '\n')


if __name__ == '__main__':
    main()
