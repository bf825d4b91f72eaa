"""The predictive chatter warning against the reactive alarm, on profiles that cross into
chatter and profiles that come close but stay quiet (benchmark, not a test).

Each profile is sampled as the dyno sends it (`rate` 1 kHz, jumps and corners kept,
linear between samples: what the sim follows), integrated as the sim does, and streamed
in 20 ms blocks through the monitor's two pure cores side by side: the reactive alarm
(`monitor.online.OnlineMonitor`) and the forecaster (`monitor.forecast.Forecaster`,
given the dyno's announced flow as the monitor node is: the dyno sends 1 s ahead, more
than the forecast horizon). Whether a run chatters is the reactive alarm's verdict
(validated against the offline classification, bench/chatter_validation.py); the
physical onset is where the oscillation it flagged began (`monitor.onset.episode_start`:
the lift's high-passed peak-to-peak over 3 ms reaching the alarm's amplitude_on).

Reported per profile: the onset, the first warning and its lead before the onset (sim
time; at real time the warning comes later by the CPU time of the forecast that raised
it: the lead "live"), the reactive alarm's latency after the onset, false warnings and
alarms on the quiet profiles, and the forecaster's CPU per forecast (median, max).

    .venv/bin/python bench/predictive_warning.py [--horizon 0.1] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from valve_twin.contract import OUTPUT_RATE_HZ
from valve_twin.core.flow_input import samples_with_corners, table_flow
from valve_twin.core.model import ValveModel
from valve_twin.core.params import LPM, ValveParams
from valve_twin.core.profiles import build_profile
from valve_twin.core.run_config import DynoConfig
from valve_twin.integrate.session import simulate_rodas, warm_up
from valve_twin.monitor.config import MonitorConfig
from valve_twin.monitor.forecast import Forecaster
from valve_twin.monitor.online import OnlineMonitor
from valve_twin.monitor.onset import episode_start

RESULTS = Path(__file__).resolve().parent / 'results'
BLOCK = int(OUTPUT_RATE_HZ * 0.02)          # samples per telemetry block (a 20 ms chunk)


def _ramp(a, b, t0, t1):
    return build_profile('ramp', q0=a * LPM, q1=b * LPM, t_start=t0, t_end=t1)


def _step(a, b, t):
    return build_profile('step', q0=a * LPM, q1=b * LPM, t_step=t)


def _seq(levels, dwell):
    return build_profile('sequence', levels=[v * LPM for v in levels], dwell=dwell)


def _sine(offset, amplitude):
    return build_profile('sine', offset=offset * LPM, amplitude=amplitude * LPM,
                         frequency=8.0)


F30, F60, F90 = ({'pretension': f} for f in (30.0, 60.0, 90.0))
M105, M205, M305 = ({'mass': m} for m in (0.0105, 0.0205, 0.0305))
# (name, model overrides, flow spec, duration [s]); the Hopf points: 53.6 L/min at
# F0 = 30 N, 124.4 at 60 N, 189.6 at 90 N (unstable below); the heavy poppets are
# bistable (they chatter after a step from rest to 100 L/min, not from 10 L/min)
CROSSING = [
    ('F0 30 N, ramp 100 -> 20 L/min in 0.2 s', F30, _ramp(100, 20, 0.1, 0.3), 0.5),
    ('F0 30 N, ramp 100 -> 20 L/min in 1 s', F30, _ramp(100, 20, 0.1, 1.1), 1.3),
    ('F0 60 N, ramp 200 -> 80 L/min in 0.3 s', F60, _ramp(200, 80, 0.1, 0.4), 0.6),
    ('F0 90 N, ramp 300 -> 150 L/min in 0.3 s', F90, _ramp(300, 150, 0.1, 0.4), 0.6),
    ('F0 30 N, steps 100, 70, 40 L/min', F30, _seq([100, 70, 40], 0.15), 0.6),
    ('F0 60 N, steps 200, 150, 100 L/min', F60, _seq([200, 150, 100], 0.15), 0.6),
    ('F0 30 N, 8 Hz sine 60 +- 40 L/min', F30, _sine(60, 40), 0.3),
    ('F0 90 N, 8 Hz sine 220 +- 60 L/min', F90, _sine(220, 60), 0.3),
    ('m 20.5 g, step 0 -> 100 L/min (start-up)', M205, _step(0, 100, 0.1), 0.4),
    ('m 30.5 g, step 0 -> 100 L/min (start-up)', M305, _step(0, 100, 0.1), 0.4),
    ('m 30.5 g, step 0 -> 80 L/min (start-up)', M305, _step(0, 80, 0.1), 0.4),
    ('m 10.5 g, step 0 -> 500 L/min (start-up)', M105, _step(0, 500, 0.1), 0.3),
]
NEAR = [                 # 2-4 L/min (1.5-3 %) above the Hopf points, or a start-up that settles
    ('F0 30 N, ramp 100 -> 57 L/min in 0.2 s', F30, _ramp(100, 57, 0.1, 0.3), 0.6),
    ('F0 60 N, ramp 200 -> 128 L/min in 0.3 s', F60, _ramp(200, 128, 0.1, 0.4), 0.7),
    ('F0 90 N, ramp 300 -> 193 L/min in 0.3 s', F90, _ramp(300, 193, 0.1, 0.4), 0.7),
    ('F0 30 N, steps 100, 60, 56 L/min', F30, _seq([100, 60, 56], 0.15), 0.6),
    ('F0 30 N, 8 Hz sine 80 +- 24 L/min', F30, _sine(80, 24), 0.4),
    ('m 20.5 g, step 0 -> 90 L/min', M205, _step(0, 90, 0.1), 0.4),
    ('m 20.5 g, step 10 -> 100 L/min (open valve)', M205, _step(10, 100, 0.1), 0.4),
    ('m 30.5 g, step 0 -> 50 L/min', M305, _step(0, 50, 0.1), 0.4),
    ('m 10.5 g, step 0 -> 100 L/min', M105, _step(0, 100, 0.1), 0.4),
    ('baseline, 8 Hz sine 50 +- 50 L/min (default)', {}, _sine(50, 50), 0.5),
    ('baseline, step 0 -> 500 L/min', {}, _step(0, 500, 0.1), 0.4),
]


def run_profile(name, overrides, spec, duration, config: MonitorConfig) -> dict:
    """One profile through the sim's integration, the alarm and the forecaster."""
    model = ValveModel(ValveParams(**overrides))
    rate = DynoConfig().rate
    k = np.arange(0, math.floor(duration * rate) + 1)
    ts, qs = samples_with_corners(spec, k / rate)          # what the dyno sends
    traj = simulate_rodas(model, table_flow(ts, qs), duration, rate_hz=OUTPUT_RATE_HZ)
    stroke = model.params.lift_max - model.params.lift_min
    mon = OnlineMonitor(model, config, OUTPUT_RATE_HZ)
    fc = Forecaster(model, config, OUTPUT_RATE_HZ)
    fc.offer_commands(np.column_stack([ts, qs]), 0.0)
    rows = np.column_stack([traj.t, traj.y, traj.q])
    warn_cpu = math.nan
    cpu = []
    for i in range(0, rows.shape[0], BLOCK):
        block = rows[i:i + BLOCK]
        mon.push(block)
        runs = fc.stats.runs
        events = fc.push(block, hold=mon.detector.active)
        if fc.stats.runs > runs:
            cpu.append(fc.stats.last_cpu_s)
        if events and events[0].active and math.isnan(warn_cpu) and len(fc.events) == 1:
            warn_cpu = fc.stats.last_cpu_s
    warnings = [e for e in fc.events if e.active]
    alarms = [e.t for e in mon.detector.events if e.active]
    onset = episode_start(traj.t, traj.x, stroke, config.amplitude_on, config.highpass_hz,
                          alarms[0]) if alarms else None
    first = warnings[0].t if warnings else None
    lead = (onset - first) if onset is not None and first is not None else None
    return {'profile': name, **overrides, 'duration_s': duration,
            'onset_s': onset, 'first_warning_s': first,
            'predicted_onset_s': warnings[0].onset_t if warnings else None,
            'lead_ms': lead * 1e3 if lead is not None else None,
            'lead_live_ms': (lead - warn_cpu) * 1e3 if lead is not None else None,
            'warnings': len(warnings), 'first_alarm_s': alarms[0] if alarms else None,
            'alarm_latency_ms': (alarms[0] - onset) * 1e3 if alarms and onset is not None
            else None,
            'alarms': len(alarms),
            'forecasts': fc.stats.runs, 'forecast_cpu_ms_median': float(np.median(cpu)) * 1e3
            if cpu else None, 'forecast_cpu_ms_max': float(np.max(cpu)) * 1e3 if cpu else None,
            'forecast_failures': fc.stats.failed}


def _ms(v):
    return '-' if v is None else f'{v:.0f}'


def report(rows: list[dict], kind: str) -> list[str]:
    lines = [f'{kind}:', f"  {'profile':46s} {'onset':>7s} {'warn':>7s} {'lead':>6s} "
             f"{'live':>6s} {'alarm':>7s} {'latency':>7s} {'cpu/fc':>7s} {'max':>6s}"]
    for r in rows:
        onset = '-' if r['onset_s'] is None else f"{r['onset_s']:.3f}"
        warn = '-' if r['first_warning_s'] is None else f"{r['first_warning_s']:.3f}"
        alarm = '-' if r['first_alarm_s'] is None else f"{r['first_alarm_s']:.3f}"
        cpu = '-' if r['forecast_cpu_ms_median'] is None else f"{r['forecast_cpu_ms_median']:.2f}"
        top = '-' if r['forecast_cpu_ms_max'] is None else f"{r['forecast_cpu_ms_max']:.1f}"
        lines.append(f"  {r['profile']:46s} {onset:>7s} {warn:>7s} {_ms(r['lead_ms']):>6s} "
                     f"{_ms(r['lead_live_ms']):>6s} {alarm:>7s} {_ms(r['alarm_latency_ms']):>7s} "
                     f"{cpu:>7s} {top:>6s}")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--horizon', type=float, default=MonitorConfig().forecast_horizon,
                        help='forecast horizon [s]')
    parser.add_argument('--json', type=Path, default=RESULTS / 'predictive_warning.json')
    args = parser.parse_args()
    config = MonitorConfig().replace(forecast_horizon=args.horizon)
    warm_up()
    t0 = time.perf_counter()
    crossing = [run_profile(*p, config) for p in CROSSING]
    near = [run_profile(*p, config) for p in NEAR]
    leads = [r['lead_ms'] for r in crossing if r['lead_ms'] is not None]
    live = [r['lead_live_ms'] for r in crossing if r['lead_live_ms'] is not None]
    summary = {
        'horizon_s': config.forecast_horizon, 'period_s': config.forecast_period,
        'persist_s': config.forecast_persist,
        'crossing_profiles': len(crossing),
        'crossing_with_onset': sum(r['onset_s'] is not None for r in crossing),
        'crossing_warned': sum(r['first_warning_s'] is not None for r in crossing),
        'crossing_warned_20ms_ahead': sum((r['lead_live_ms'] or -1) >= 20 for r in crossing),
        'lead_ms_min': min(leads) if leads else None,
        'lead_ms_median': float(np.median(leads)) if leads else None,
        'lead_live_ms_min': min(live) if live else None,
        'alarm_latency_ms_median': float(np.median(
            [r['alarm_latency_ms'] for r in crossing if r['alarm_latency_ms'] is not None])),
        'near_profiles': len(near),
        'near_with_onset': sum(r['onset_s'] is not None for r in near),
        'near_false_warnings': sum(r['warnings'] for r in near),
        'near_false_alarms': sum(r['alarms'] for r in near),
        'wall_s': time.perf_counter() - t0,
    }
    text = report(crossing, 'crossing into chatter') + report(near, 'close but quiet') + [
        f"horizon {summary['horizon_s'] * 1e3:.0f} ms, a forecast every "
        f"{summary['period_s'] * 1e3:.0f} ms: {summary['crossing_warned']} of "
        f"{summary['crossing_profiles']} crossings warned, "
        f"{summary['crossing_warned_20ms_ahead']} at least 20 ms ahead at real time; lead "
        f"min {_ms(summary['lead_ms_min'])} / median {_ms(summary['lead_ms_median'])} ms; "
        f"reactive alarm latency median {summary['alarm_latency_ms_median']:.0f} ms after "
        f"onset; quiet profiles: {summary['near_false_warnings']} false warnings, "
        f"{summary['near_false_alarms']} false alarms"]
    print('\n'.join(text))
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({'summary': summary, 'crossing': crossing, 'near': near},
                                    indent=1))
    args.json.with_suffix('.txt').write_text('\n'.join(text) + '\n')


if __name__ == '__main__':
    main()
