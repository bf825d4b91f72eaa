"""Write a synthetic rig recording: the valve simulated with stated true parameters and
measured by model sensors (valve_twin.calibrate.synthetic_rig), as a CSV table and a
rosbag2 bag of MCAP (the contract of docs/calibration.md), deterministic for a seed.

    python recordings/make_rig.py [--out recordings/rig] [--duration S] [--seed N]
        [--set NAME=VALUE ...]            true ValveParams fields, SI (default mass=0.0205)
        [--profile KIND --profile-set NAME=VALUE ...]   a core.profiles profile, SI
        [--p-rate HZ] [--p-bandwidth HZ] [--p-order 1|2] [--p-noise FRACTION]
        [--p-offset PA] [--p-drift PA_PER_S] [--q-rate HZ] [--q-noise FRACTION] [--no-lift]

Writes OUT.csv (t [s], q [m³/s], p [Pa], x [m]; the true parameters, the sensors and the
seed as `# key = value` lines) and the bag OUT/ (flow on /dyno/flow_rate, pressure on
/rig/pressure, lift on /rig/lift; the same keys in its `valve_twin_rig` metadata record).
The default (0.4 s at 20 kHz) makes about 0.7 MB of CSV and 0.5 MB of bag.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from valve_twin.calibrate.rig_files import write_rig_bag, write_rig_table
from valve_twin.calibrate.synthetic_rig import (default_sensors, HEAVY_POPPET, make_rig,
                                                Sensor)
from valve_twin.core.params import ValveParams
from valve_twin.core.profiles import build_profile
from valve_twin.errors import ParameterError

OUT = Path(__file__).with_name('rig')


def _pairs(items: list[str], what: str) -> dict[str, float]:
    out = {}
    for item in items:
        name, sep, value = item.partition('=')
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise ParameterError(f'{what} {item!r} must be NAME=NUMBER') from None
        if not sep:
            raise ParameterError(f'{what} {item!r} must be NAME=NUMBER')
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--out', type=Path, default=OUT, help='OUT.csv and the bag OUT/')
    parser.add_argument('--duration', type=float, help='[s] (default 0.4 with the default '
                        'profile)')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--set', action='append', default=[], metavar='NAME=VALUE')
    parser.add_argument('--profile', help='a profile kind (default: steps, ramps, chatter)')
    parser.add_argument('--profile-set', action='append', default=[], metavar='NAME=VALUE')
    sensors = default_sensors()
    p, q = sensors['p'], sensors['q']
    parser.add_argument('--p-rate', type=float, default=p.rate_hz, help='[Hz]')
    parser.add_argument('--p-bandwidth', type=float, default=p.bandwidth_hz, help='[Hz]')
    parser.add_argument('--p-order', type=int, default=p.order, choices=(1, 2))
    parser.add_argument('--p-noise', type=float, default=p.noise, help='[fraction of range]')
    parser.add_argument('--p-offset', type=float, default=p.offset, help='[Pa]')
    parser.add_argument('--p-drift', type=float, default=p.drift, help='[Pa/s]')
    parser.add_argument('--q-rate', type=float, default=q.rate_hz, help='[Hz]')
    parser.add_argument('--q-noise', type=float, default=q.noise, help='[fraction of range]')
    parser.add_argument('--no-lift', action='store_true', help='no /rig/lift, no column x')
    args = parser.parse_args(argv)
    try:
        params = ValveParams().replace(**{'mass': HEAVY_POPPET, **_pairs(args.set, '--set')})
        spec = None
        if args.profile:
            spec = build_profile(args.profile, **_pairs(args.profile_set, '--profile-set'))
        chosen = {'p': Sensor(args.p_rate, args.p_bandwidth, order=args.p_order,
                              noise=args.p_noise, offset=args.p_offset, drift=args.p_drift),
                  'q': Sensor(args.q_rate, noise=args.q_noise)}
        if args.no_lift:
            chosen['x'] = None
        rig = make_rig(params, spec, args.duration, chosen, seed=args.seed)
        csv = args.out.with_suffix('.csv')
        for target in (csv, args.out):
            if target.exists():
                raise ParameterError(f'{target} exists (never overwritten)')
        data = rig.rig_data()
        write_rig_table(data, csv)
        write_rig_bag(rig.signals, args.out, data.meta)
    except ParameterError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    print(f'wrote {csv} ({data.n} rows) and the bag {args.out}/')
    return 0


if __name__ == '__main__':
    sys.exit(main())
