"""Study `exponent-bands`: lambda_1 of the 'chaotic' cells with 95 % confidence bands.

Pure module. For the pretensioned valve (30, 60, 90 N) at 10 L/min: `analysis.
exponent_bands.renormalisation_check` over 12 members of 0.04 s each (quick: 4 of
0.01 s) for renormalisation intervals 10, 20 and 50 us (quick: 20 and 50 us). Writes
stability_exponent_bands.png, bands.parquet and summary.json.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from valve_twin.studies.outputs import write_rows, write_summary

CASES = ((30.0, 10.0), (60.0, 10.0), (90.0, 10.0))     # (pretension [N], flow [L/min])
RENORM_DTS = (1e-5, 2e-5, 5e-5)                        # [s]


def run_study(out: Path, *, quick: bool = False, scheduler: str | None = None,
              workers: int | None = None, progress: bool = True) -> dict[str, Any]:
    """The bands, their figure and figures of merit; the summary. One process."""
    from valve_twin.analysis.exponent_bands import bands_agree, renormalisation_check
    from valve_twin.analysis.figures import plot_bands
    from valve_twin.core.model import ValveModel
    from valve_twin.core.params import ValveParams
    del scheduler, workers, progress
    clock = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    members, t_total = (4, 0.01) if quick else (12, 0.04)
    intervals = RENORM_DTS[1:] if quick else RENORM_DTS
    rows, panels, cases = [], [], []
    for f0, q_lpm in CASES[:1] if quick else CASES:
        model = ValveModel(ValveParams().replace(pretension=f0))
        bands = renormalisation_check(model, q_lpm, intervals, members=members,
                                      t_total=t_total)
        panels.append((f'F0 = {f0:g} N', bands))
        cases.append({'pretension': f0, 'q_lpm': q_lpm, 'agree': bands_agree(bands)})
        rows += [{'pretension': f0, 'q_lpm': q_lpm, 'renorm_dt_s': b.renorm_dt,
                  'members': int(b.members.size), 't_total_s': b.t_total,
                  'mean': b.mean, 'half_width': b.half_width, 'lowest': b.spread[0],
                  'highest': b.spread[1]} for b in bands]
    files = [out / 'stability_exponent_bands.png']
    plot_bands(panels, files[0])
    files.append(write_rows(rows, out / 'bands.parquet'))
    summary = {'study': 'exponent-bands', 'quick': quick, 'cases': cases, 'bands': rows,
               'wall_s': time.perf_counter() - clock,
               'files': [str(f) for f in files] + [str(out / 'summary.json')]}
    write_summary(summary, out / 'summary.json')
    return summary
