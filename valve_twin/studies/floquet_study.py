"""Study `floquet`: periodic orbits by shooting and their Floquet multipliers.

Pure module. Three sets (`analysis.floquet`): the F0 = 30 N Hopf cycle at fractions of its
Hopf flow, with the normal form's predictions exp(-2 Re lambda T) and exp(lambda_3 T)
(also at 0.95 q_H for 60 and 90 N); the F0 = 30 N period-1 family continued from the
Hopf point down to 10 L/min (its seat grazing and flips); the heavy poppets' chatter
cycles at 100 L/min (0.0305 kg continued down to 60 L/min; 0.0205 kg period 1 and 2, and
period 1 at 120 and 150 L/min, continued from 120 down to 96 L/min).
Every multiplier set is checked against a finite-difference monodromy. Writes
stability_floquet.png, stability_floquet_heavy.png, orbits.parquet and summary.json.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from valve_twin.studies.outputs import write_rows, write_summary

HOPF_FRACTIONS = (0.8, 0.9, 0.95, 0.98, 0.99)
PRETENSIONS = ((30.0, 80.0), (60.0, 160.0), (90.0, 240.0))   # (F0 [N], search up to [L/min])


def orbit_row(orbit, **extra) -> dict[str, Any]:
    """One orbit as a flat row: flow [L/min], frequency [Hz], multipliers, lift range [um]."""
    from valve_twin.core.model import si_to_lpm
    mu = orbit.nontrivial_multipliers
    return {'q_lpm': float(si_to_lpm(orbit.q)), 'frequency_hz': orbit.frequency_hz,
            'mu_1_re': float(mu[0].real), 'mu_1_im': float(mu[0].imag),
            'mu_2_abs': float(abs(mu[1])), 'trivial_minus_1': float(abs(
                orbit.trivial_multiplier - 1.0)), 'x_min_um': orbit.x_min * 1e6,
            'x_max_um': orbit.x_max * 1e6, 'closure': orbit.closure,
            'touches_seat': orbit.touches_seat, 'touches_upper': orbit.touches_upper,
            **extra}


def _fd_check(model, orbit) -> float:
    """Largest |multiplier| difference between the variational and a finite-difference
    monodromy (eigenvalues sorted by modulus)."""
    from valve_twin.analysis.floquet import monodromy_by_differences
    fd = np.linalg.eigvals(monodromy_by_differences(model, orbit.q, orbit.y0, orbit.period))
    fd = fd[np.argsort(-np.abs(fd))]
    return float(np.abs(fd - orbit.multipliers).max())


def hopf_cycles(quick: bool) -> list[dict[str, Any]]:
    """The Hopf cycles below each Hopf point, with the normal form's multipliers."""
    from valve_twin.analysis.bifurcation import equilibrium_branch, hopf_points
    from valve_twin.analysis.floquet import orbit_from_run
    from valve_twin.core.model import lpm_to_si, si_to_lpm, ValveModel
    from valve_twin.core.params import ValveParams
    rows = []
    for f0, hi in PRETENSIONS[:1] if quick else PRETENSIONS:
        params = ValveParams().replace(pretension=f0)
        model = ValveModel(params)
        (hopf,) = hopf_points(params, lpm_to_si(0.5 * hi), lpm_to_si(hi), n_flows=11)
        for frac in ((0.95,) if quick or f0 != 30.0 else HOPF_FRACTIONS):
            q = frac * hopf.q
            eq = equilibrium_branch(params, [q]).y(0)
            eig = np.linalg.eigvals(model.jacobian(eq, q))
            orbit = orbit_from_run(model, q, eq * np.array([1.05, 1.0, 1.0]), 0.08)
            rows.append(orbit_row(
                orbit, set='hopf', pretension=f0, fraction_of_q_hopf=frac,
                q_hopf_lpm=float(si_to_lpm(hopf.q)), f_hopf_hz=float(hopf.frequency_hz),
                normal_form_mu_1=float(np.exp(-2.0 * eig.real.max() * orbit.period)),
                normal_form_mu_2=float(np.exp(eig.real.min() * orbit.period)),
                fd_difference=_fd_check(model, orbit)))
    return rows


def pretension_family(quick: bool):
    """The F0 = 30 N period-1 orbits from the Hopf point down to 10 L/min (quick: 34)."""
    from valve_twin.analysis.bifurcation import equilibrium_branch, hopf_points
    from valve_twin.analysis.floquet import orbit_family, orbit_from_run
    from valve_twin.core.model import lpm_to_si, ValveModel
    from valve_twin.core.params import ValveParams
    params = ValveParams().replace(pretension=30.0)
    model = ValveModel(params)
    (hopf,) = hopf_points(params, lpm_to_si(30.0), lpm_to_si(80.0), n_flows=11)
    q0 = lpm_to_si(37.5)
    start = equilibrium_branch(params, [q0]).y(0) * np.array([1.05, 1.0, 1.0])
    first = orbit_from_run(model, q0, start, 0.08)
    step = 0.5 if quick else 0.1
    upper = orbit_family(model, np.linspace(q0, 0.999 * hopf.q, 6 if quick else 80)[1:],
                         first)
    lower = orbit_family(model, lpm_to_si(np.arange(37.5 - step, (34.0 if quick else 10.0)
                                                    - 0.05, -step)), first)
    return params, lower[::-1] + [first] + upper


def heavy_cycles(quick: bool):
    """The chatter cycles, and the period-1 families: 0.0305 kg from 100 down to 60 L/min,
    0.0205 kg from 120 down to 96 L/min (not when quick)."""
    from valve_twin.analysis.floquet import orbit_family, orbit_from_run
    from valve_twin.core.model import lpm_to_si, ValveModel
    from valve_twin.core.params import ValveParams
    rows = []
    families: dict[str, list] = {}
    for mass, q_lpm, k in ((0.0305, 100.0, 1), (0.0205, 100.0, 1), (0.0205, 100.0, 2),
                           (0.0205, 120.0, 1), (0.0205, 150.0, 1)):
        if quick and (mass, q_lpm, k) not in ((0.0305, 100.0, 1), (0.0205, 100.0, 2)):
            continue
        params = ValveParams().replace(mass=mass)
        model = ValveModel(params)
        orbit = orbit_from_run(model, lpm_to_si(q_lpm), (0.0, 0.0, 0.0), 0.2,
                               level=0.5 * params.stroke, crossings_per_period=k)
        rows.append(orbit_row(orbit, set='heavy', mass=mass, crossings_per_period=k,
                              floquet_exponent_1=float(orbit.floquet_exponents[0]),
                              fd_difference=_fd_check(model, orbit)))
        if quick:
            continue
        if (mass, q_lpm) == (0.0305, 100.0):
            families['0.0305kg'] = [orbit] + orbit_family(
                model, lpm_to_si(np.arange(99.0, 59.5, -1.0)), orbit, section='lift_level')
        if (mass, q_lpm) == (0.0205, 120.0):
            families['0.0205kg'] = [orbit] + orbit_family(
                model, lpm_to_si(np.arange(119.0, 95.5, -1.0)), orbit, section='lift_level')
    return rows, families


def run_study(out: Path, *, quick: bool = False, scheduler: str | None = None,
              workers: int | None = None, progress: bool = True) -> dict[str, Any]:
    """The orbits, their figures and figures of merit; the summary. One process."""
    from valve_twin.analysis.figures import plot_orbit_family
    from valve_twin.analysis.floquet import family_crossings
    from valve_twin.core.model import si_to_lpm
    del scheduler, workers, progress                  # in-process, quick enough
    clock = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = hopf_cycles(quick)
    params, family = pretension_family(quick)
    files = [out / 'stability_floquet.png']
    plot_orbit_family(family, files[0], 'F0 = 30 N: period-1 orbits below the Hopf point')
    heavy, families = heavy_cycles(quick)
    rows += heavy
    rows += [orbit_row(o, set='family_30N') for o in family]
    lead = lambda o: o.nontrivial_multipliers[0].real           # noqa: E731
    summary: dict[str, Any] = {
        'study': 'floquet', 'quick': quick,
        'family_30N': {'orbits': len(family),
                       'q_range_lpm': [float(si_to_lpm(family[0].q)),
                                       float(si_to_lpm(family[-1].q))],
                       'seat_grazing_lpm': [float(si_to_lpm(v)) for v in family_crossings(
                           family, lambda o: o.x_min - params.lift_min)],
                       'mu_1_crosses_minus_1_lpm': [float(si_to_lpm(v)) for v in
                                                    family_crossings(family, lead, -1.0)]},
        'hopf_cycles': [r for r in rows if r['set'] == 'hopf'], 'heavy_cycles': heavy}
    for name, heavy_family in families.items():
        if name == '0.0305kg':
            files.append(out / 'stability_floquet_heavy.png')
            plot_orbit_family(heavy_family, files[-1], 'm = 0.0305 kg: the chatter cycle '
                              'continued down from 100 L/min')
        rows += [orbit_row(o, set=f'family_{name}') for o in heavy_family]
        flows = [float(si_to_lpm(o.q)) for o in heavy_family]
        summary[f'family_{name}'] = {
            'orbits': len(heavy_family), 'q_range_lpm': [min(flows), max(flows)],
            'mu_1_crosses_minus_1_lpm': [float(si_to_lpm(v)) for v in
                                         family_crossings(heavy_family, lead, -1.0)]}
    files.append(write_rows(rows, out / 'orbits.parquet'))
    summary['wall_s'] = time.perf_counter() - clock
    summary['files'] = [str(f) for f in files] + [str(out / 'summary.json')]
    write_summary(summary, out / 'summary.json')
    return summary
