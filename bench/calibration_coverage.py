"""Coverage of `valve-twin calibrate`'s 95 % intervals over noise seeds.

Not a test: one run on this machine. For each seed a synthetic rig is made from true
parameters the fit does not know (the heavy poppet, damping 9 N s/m, pretension 0.40 N,
spring 220 N/m, alpha 7.0, bleed area 2.9e-6 m², compressibility 8.0e-10 1/Pa; the default
rig profile: steps, ramps and a chattering span), measured by the pressure transducer at
10 kHz through a 5 kHz first-order filter with noise 1 % of the pressure's range, a 2 kPa
offset and a 1 kPa/s drift, the dyno's flow at 1 kHz (noise `--q-noise` of its range) and,
unless `--no-lift`, the lift at 20 kHz. The fit starts from the paper's valve with the heavy
poppet. Per parameter: how often the interval holds the truth (the propagated intervals
`calibrate` reports, and the Newey-West ones for comparison), how often it is reported not
identifiable, the median |z| and the median relative error; the held-out chatter
frequency ratio (twin / measured); the fit's wall time.

    .venv/bin/python bench/calibration_coverage.py [--seeds 20] [--workers 2] [--q-noise 0.0002]
        [--no-lift] [--json bench/results/calibration_coverage.json]
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import statistics
import sys
import time
from pathlib import Path

TRUE = {'damping': 9.0, 'pretension': 0.40, 'spring_stiffness': 220.0,
        'flow_area_factor': 7.0, 'bleed_area': 2.9e-6, 'compressibility': 8.0e-10}
NAMES = tuple(TRUE)


def one_seed(job: tuple[int, float, bool]) -> dict:
    seed, q_noise, lift = job
    from valve_twin.calibrate.calibration import calibrate
    from valve_twin.calibrate.synthetic_rig import HEAVY_POPPET, Sensor, make_rig
    from valve_twin.core.params import ValveParams
    start = ValveParams().replace(mass=HEAVY_POPPET)
    sensors = {'p': Sensor(10_000.0, 5_000.0, noise=0.01, offset=2_000.0, drift=1_000.0),
               'q': Sensor(1_000.0, noise=q_noise)}
    if not lift:
        sensors['x'] = None
    rig = make_rig(start.replace(**TRUE), sensors=sensors, seed=seed)
    t0 = time.perf_counter()
    cal = calibrate(rig.rig_data(), NAMES, start, p_bandwidth_hz=5_000.0,
                    x_bandwidth_hz=10_000.0 if lift else None)
    wall = time.perf_counter() - t0
    f = cal.fit
    row = {'seed': seed, 'wall_s': wall, 'twin_runs': f.evaluations, 'params': {}}
    for n in NAMES:
        truth = TRUE[n]
        est = f.values[n]
        sd, sd_hac = f.log_sd[n], f.log_sd_hac.get(n, math.nan)
        lo, hi = f.interval[n]
        z = (math.log(est) - math.log(truth)) / sd if f.identifiable[n] else math.nan
        z_hac = (math.log(est) - math.log(truth)) / sd_hac if sd_hac > 0 else math.nan
        row['params'][n] = {'estimate': est, 'identifiable': f.identifiable[n],
                            'covered': bool(f.identifiable[n] and lo <= truth <= hi),
                            'covered_hac': bool(abs(z_hac) <= 1.96),
                            'z': z, 'z_hac': z_hac, 'relative_error': est / truth - 1.0,
                            'log_sd': sd}
    spans = cal.held_out.get('spans', [])
    row['chatter_frequency_ratio'] = spans[0]['frequency_ratio'] if spans else None
    print(f'seed {seed}: {wall:.0f} s, ' + ', '.join(
        f'{n} {"ok" if p["covered"] else "NI" if not p["identifiable"] else "out"}'
        for n, p in row['params'].items()), flush=True)
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seeds', type=int, default=20)
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--q-noise', type=float, default=0.0002)
    parser.add_argument('--no-lift', action='store_true')
    parser.add_argument('--json', type=Path)
    args = parser.parse_args()
    jobs = [(s, args.q_noise, not args.no_lift) for s in range(args.seeds)]
    with multiprocessing.get_context('spawn').Pool(args.workers) as pool:
        rows = pool.map(one_seed, jobs, chunksize=1)
    summary = {}
    for n in NAMES:
        got = [r['params'][n] for r in rows]
        ident = [p for p in got if p['identifiable']]
        summary[n] = {
            'true': TRUE[n],
            'coverage': sum(p['covered'] for p in got) / len(got),
            'coverage_of_identified': (sum(p['covered'] for p in ident) / len(ident)
                                       if ident else None),
            'coverage_hac': sum(p['covered_hac'] for p in got) / len(got),
            'not_identifiable': len(got) - len(ident),
            'median_abs_z': statistics.median(abs(p['z']) for p in ident) if ident else None,
            'median_abs_relative_error': statistics.median(abs(p['relative_error'])
                                                           for p in got),
            'median_relative_std': statistics.median(p['log_sd'] for p in ident)
            if ident else None,
        }
    ratios = [r['chatter_frequency_ratio'] for r in rows if r['chatter_frequency_ratio']]
    out = {'what': __doc__.split('\n\n')[1].replace('\n', ' '),
           'seeds': args.seeds, 'q_noise': args.q_noise, 'lift': not args.no_lift,
           'per_parameter': summary,
           'chatter_frequency_ratio': {'median': statistics.median(ratios) if ratios else None,
                                       'min': min(ratios, default=None),
                                       'max': max(ratios, default=None)},
           'wall_s_median': statistics.median(r['wall_s'] for r in rows),
           'runs': rows}
    text = [f'{args.seeds} seeds, flow noise {args.q_noise:g}, lift '
            f'{"yes" if out["lift"] else "no"}; fit wall time median {out["wall_s_median"]:.0f} s',
            f'  {"parameter":18} {"coverage":>9} {"of ident.":>9} {"NW cov.":>8} '
            f'{"not id.":>7} {"med |z|":>8} {"med |err|":>9} {"med std":>8}']

    def fmt(v, spec):
        return format(v, spec) if v is not None else '-'
    for n, s in summary.items():
        text.append(f'  {n:18} {s["coverage"]:9.0%} {fmt(s["coverage_of_identified"], "9.0%")} '
                    f'{s["coverage_hac"]:8.0%} {s["not_identifiable"]:7d} '
                    f'{fmt(s["median_abs_z"], "8.2f")} {s["median_abs_relative_error"]:9.2%} '
                    f'{fmt(s["median_relative_std"], "8.2%")}')
    c = out['chatter_frequency_ratio']
    if c['median'] is not None:
        text.append(f'  held out: chatter frequency twin/measured median {c["median"]:.3f} '
                    f'({c["min"]:.3f}-{c["max"]:.3f})')
    print('\n'.join(text))
    if args.json:
        args.json.write_text(json.dumps(out, indent=2, default=str) + '\n', encoding='utf-8')
        args.json.with_suffix('.txt').write_text('\n'.join(text) + '\n', encoding='utf-8')

if __name__ == '__main__':
    sys.exit(main())
