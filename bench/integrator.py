"""Benchmark of the valve integrator on the 32 cells of the paper's Tab. 1 and Tab. 2.

Not a test: prints measured ratios side by side from one run on this machine. For each
cell (from rest, 0.2 s, rtol 1e-6, the project's default parameters and tolerances):
RTF (median of 3), steps, f-evaluations, the error max|x - x_ref| / x2 against a
tight-tolerance reference (the same integrator at rtol 1e-10 with 1e-4 times tighter
absolute tolerances, itself cross-checked against scipy Radau at rtol 1e-10 on three
cells), and for cells that chatter the dominant frequency against the reference's
(irregular chatter: the spectral centroid, averaged over 0.1-1.0 s of both runs).
scipy Radau and LSODA run the same cells over the first 0.05 s at the
same tolerances, and the speed ratio is measured there, in the same run.

    .venv/bin/python bench/integrator.py [--quick] [--json bench/results/integrator.json]
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
from scipy.integrate import solve_ivp

from valve_twin.contract import OUTPUT_RATE_HZ
from valve_twin.core import compiled
from valve_twin.core.flow_input import constant_flow
from valve_twin.core.model import lpm_to_si, ValveModel
from valve_twin.core.params import ValveParams
from valve_twin.integrate.reference import default_atol as radau_atol
from valve_twin.integrate.reference import simulate_radau
from valve_twin.integrate.session import default_atol, simulate_rodas, warm_up
from valve_twin.studies.cases import stability_table_cells

DURATION = 0.2        # s, from rest
LONG_DURATION = 1.0   # s: irregular chatter, its centroid averaged over 0.1 s windows
WINDOW = 0.1          # s
RATE = OUTPUT_RATE_HZ  # Hz output grid
RTOL = 1e-6
REF_RTOL = 1e-10
SCIPY_HORIZON = 0.05  # s: opening transient and settling (scipy is too slow for 0.2 s)
CROSS_CHECK_HORIZON = 0.01  # s: our rtol-1e-10 reference against Radau at rtol 1e-10
REPEATS = 3


def dominant_frequency(t: np.ndarray, x: np.ndarray) -> float:
    """Peak of the Hann-windowed, 8x zero-padded spectrum of x, parabolically refined [Hz]."""
    x = x - x.mean()
    n = x.size
    spec = np.abs(np.fft.rfft(x * np.hanning(n), 8 * n))
    freqs = np.fft.rfftfreq(8 * n, t[1] - t[0])
    k = int(np.argmax(spec[1:]) + 1)
    if 1 <= k < spec.size - 1:
        a, b, c = np.log(spec[k - 1:k + 2] + 1e-300)
        k = k + 0.5 * (a - c) / (a - 2 * b + c)
    return float(k * (freqs[1] - freqs[0]))


def spectral_centroid(t: np.ndarray, x: np.ndarray) -> float:
    """Power-weighted mean frequency of the Welch PSD of x [Hz] (for broadband motion)."""
    from scipy.signal import welch
    freqs, psd = welch(x - x.mean(), fs=1.0 / (t[1] - t[0]), nperseg=min(512, x.size))
    return float(np.sum(freqs * psd) / np.sum(psd))


def chatters(t: np.ndarray, x: np.ndarray, stroke: float) -> bool:
    """Sustained motion in the second half of the run: peak-to-peak > 1 % of the stroke."""
    tail = x[t >= t[-1] / 2]
    return bool(np.ptp(tail) > 0.01 * stroke)



def run_cell(cell, repeats: int) -> dict:
    params = ValveParams().replace(**cell.overrides)
    model = ValveModel(params)
    spec = constant_flow(lpm_to_si(cell.q_lpm))
    stroke = params.stroke
    ref = simulate_rodas(model, spec, DURATION, rate_hz=RATE, rtol=REF_RTOL,
                         atol=default_atol(1e-6) * 1e-4)
    runs = [simulate_rodas(model, spec, DURATION, rate_hz=RATE, rtol=RTOL)
            for _ in range(repeats)]
    fast = runs[0]
    row = {
        'cell': cell.name, 'paper_class': cell.paper_class,
        'rtf': statistics.median(r.rtf for r in runs),
        'steps': fast.stats.steps, 'rejected': fast.stats.rejected, 'nfev': fast.stats.nfev,
        'error': float(np.max(np.abs(fast.x - ref.x)) / stroke),
        'ref_steps': ref.stats.steps, 'ref_rtf': ref.rtf,
        'chatters': chatters(ref.t, ref.x, stroke),
    }
    if row['chatters']:
        # Periodic chatter: the spectral peak over 0.1-0.2 s. Irregular chatter (the
        # trajectories of the two tolerances part by more than 1 % of the stroke, as
        # chaotic motion does): a broadband spectrum whose peak location is not a stable
        # statistic, so the power-weighted centroid is compared instead, averaged over
        # the 0.1 s windows of 0.1-1.0 s: one window's centroid scatters by +-1.6 % along
        # a single chaotic trajectory (T2_F090_Q50), more than the 1 % compared.
        half = ref.t >= DURATION / 2
        irregular = row['error'] > 0.01
        if irregular:
            f_ref, scatter = mean_window_centroid(model, spec, REF_RTOL,
                                                  default_atol(1e-6) * 1e-4)
            f_fast, _ = mean_window_centroid(model, spec, RTOL, None)
            row.update(centroid_window_scatter=scatter)
        else:
            f_ref = dominant_frequency(ref.t[half], ref.x[half])
            f_fast = dominant_frequency(fast.t[half], fast.x[half])
        row.update(irregular=irregular, f_ref_hz=f_ref, f_hz=f_fast,
                   f_rel_error=abs(f_fast - f_ref) / f_ref)
    return row


def mean_window_centroid(model, spec, rtol, atol) -> tuple[float, float]:
    """Mean spectral centroid [Hz] of x over the 0.1 s windows of 0.1-1.0 s from rest, and
    the windows' relative scatter (standard deviation / mean)."""
    traj = simulate_rodas(model, spec, LONG_DURATION, rate_hz=RATE, rtol=rtol, atol=atol)
    starts = np.arange(DURATION / 2, LONG_DURATION - 1e-9, WINDOW)
    values = [spectral_centroid(traj.t[(traj.t >= a) & (traj.t < a + WINDOW)],
                                traj.x[(traj.t >= a) & (traj.t < a + WINDOW)])
              for a in starts]
    return float(np.mean(values)), float(np.std(values) / np.mean(values))


def scipy_ratio(cell) -> dict:
    """RTF of rodas4, Radau and LSODA over the opening transient, same tolerances."""
    model = ValveModel(ValveParams().replace(**cell.overrides))
    q = lpm_to_si(cell.q_lpm)
    pv = model.pv
    ours = simulate_rodas(model, constant_flow(q), SCIPY_HORIZON, rate_hz=RATE, rtol=RTOL)
    out = {'cell': cell.name, 'rodas4_rtf': ours.rtf}
    for method in ('Radau', 'LSODA'):
        t0 = time.perf_counter()
        sol = solve_ivp(lambda t, y: compiled.rhs(y, q, pv), (0.0, SCIPY_HORIZON),
                        np.zeros(3), method=method, rtol=RTOL, atol=radau_atol(RTOL),
                        jac=lambda t, y: compiled.jacobian(y, pv), t_eval=ours.t)
        wall = time.perf_counter() - t0
        err = float(np.max(np.abs(sol.y[0] - ours.x))) / model.params.stroke \
            if sol.success else float('nan')
        out[f'{method.lower()}_rtf'] = SCIPY_HORIZON / wall
        out[f'{method.lower()}_vs_rodas4_dx'] = err
        out[f'speedup_vs_{method.lower()}'] = ours.rtf / (SCIPY_HORIZON / wall)
    return out


def cross_check_reference() -> list[dict]:
    """Our rtol-1e-10 reference against scipy Radau at rtol 1e-10 on three cells (10 ms)."""
    picks = [({'mass': 0.0005}, 10.0), ({'pretension': 0.0}, 500.0), ({'mass': 0.0305}, 100.0)]
    rows = []
    for overrides, q_lpm in picks:
        model = ValveModel(ValveParams().replace(**overrides))
        ref = simulate_rodas(model, constant_flow(lpm_to_si(q_lpm)), CROSS_CHECK_HORIZON,
                             rate_hz=RATE, rtol=REF_RTOL, atol=default_atol(1e-6) * 1e-4)
        rad = simulate_radau(model, lpm_to_si(q_lpm), CROSS_CHECK_HORIZON, rate_hz=RATE,
                             rtol=REF_RTOL, atol=radau_atol(1e-6) * 1e-4)
        rows.append({'overrides': overrides, 'q_lpm': q_lpm,
                     'max_dx_over_stroke': float(np.max(np.abs(ref.x - rad.x)))
                     / model.params.stroke})
    return rows


def first_call_latency() -> dict:
    """Seconds to import and run a first step: with an empty cache and with the cache."""
    code = ('import time; t=time.perf_counter(); '
            'from valve_twin.integrate.session import warm_up; warm_up(); '
            'print(time.perf_counter()-t)')
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=tmp)
        for label in ('cold_compile_s', 'cached_s'):
            proc = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True,
                                  text=True, check=True)
            out[label] = float(proc.stdout.strip().splitlines()[-1])
    return out


def summary(values: list[float]) -> str:
    return (f'min {min(values):10.3g}   median {statistics.median(values):10.3g}   '
            f'max {max(values):10.3g}')


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='1 repeat, no scipy, no latency')
    parser.add_argument('--json', type=Path, help='also write the results as JSON')
    args = parser.parse_args()
    warm_up()
    cells = stability_table_cells()
    repeats = 1 if args.quick else REPEATS
    print(f'{"cell":22} {"RTF":>8} {"steps":>8} {"rej":>6} {"nfev":>9} {"err/x2":>9} '
          f'{"f_ref Hz":>9} {"df/f":>8}')
    rows = []
    for cell in cells:
        row = run_cell(cell, repeats)
        rows.append(row)
        freq = (f'{row["f_ref_hz"]:9.1f} {row["f_rel_error"]:8.1e}'
                f'{" (centroid, 0.1-1 s)" if row["irregular"] else ""}' if row['chatters']
                else f'{"-":>9} {"-":>8}')
        print(f'{row["cell"]:22} {row["rtf"]:8.3g} {row["steps"]:8d} {row["rejected"]:6d} '
              f'{row["nfev"]:9d} {row["error"]:9.1e} {freq}', flush=True)
    settled = [r['error'] for r in rows if not r['chatters']]
    chat = [r['f_rel_error'] for r in rows if r['chatters']]
    print(f'\nRTF                      {summary([r["rtf"] for r in rows])}')
    print(f'error/x2 (settle or pin) {summary(settled)}   ({len(settled)} cells)')
    if chat:
        print(f'chatter |df|/f           {summary(chat)}   ({len(chat)} cells)')
    result = {'rows': rows, 'rtol': RTOL, 'duration_s': DURATION}
    if not args.quick:
        pv = ValveModel().pv            # compile (or load) the callbacks outside the timing
        compiled.rhs(np.zeros(3), 0.0, pv)
        compiled.jacobian(np.zeros(3), pv)
        print(f'\nscipy over the first {SCIPY_HORIZON * 1e3:g} ms (same rtol/atol), '
              'speed ratio = RTF(rodas4) / RTF(scipy):')
        ratios = []
        for cell in cells:
            r = scipy_ratio(cell)
            ratios.append(r)
            print(f'{r["cell"]:22} rodas4 {r["rodas4_rtf"]:8.3g}  Radau {r["radau_rtf"]:8.3g} '
                  f'(x{r["speedup_vs_radau"]:7.0f}, dx {r["radau_vs_rodas4_dx"]:7.1e})  '
                  f'LSODA {r["lsoda_rtf"]:8.3g} (x{r["speedup_vs_lsoda"]:7.0f}, '
                  f'dx {r["lsoda_vs_rodas4_dx"]:7.1e})', flush=True)
        print(f'speed-up vs Radau        {summary([r["speedup_vs_radau"] for r in ratios])}')
        print(f'speed-up vs LSODA        {summary([r["speedup_vs_lsoda"] for r in ratios])}')
        checks = cross_check_reference()
        for c in checks:
            print(f'reference vs scipy Radau (rtol 1e-10, 10 ms) {c["overrides"]} '
                  f'Q={c["q_lpm"]:g}: max|dx|/x2 = {c["max_dx_over_stroke"]:.1e}')
        latency = first_call_latency()
        print(f'first call: {latency["cold_compile_s"]:.1f} s with an empty numba cache, '
              f'{latency["cached_s"]:.2f} s with the cache')
        result.update(scipy=ratios, reference_check=checks, latency=latency)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=2))


if __name__ == '__main__':
    main()
