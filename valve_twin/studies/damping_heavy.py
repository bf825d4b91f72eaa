"""Study `damping-heavy`: the paper's damping threshold (Sec. 3C-5), for heavy poppets.

Pure module. The paper: chattering "significant at low damping of c < 100 N s/m,
effectively vanishes at c > 200 N s/m, even for large volumetric flow rates"; it does not
say which mass its damping study used. For the baseline 0.69 g poppet the poppet-on-oil
mode is near-critically damped already at c = 10 N s/m, so the parametric study `damping`
finds chatter only at c = 1. This study repeats it for the heavy poppets of Tab. 1
(0.0205 and 0.0305 kg, with the baseline for reference) at 100 and 500 L/min, c = 1 to
400 N s/m, each case a 0.2 s run from rest classed by the project's criterion
(studies.case_metrics: `unstable` = sustained oscillation, `transient_chatter` = at
least 3 rebounds from the upper stop before settling, `stable`).

Per (mass, flow) the summary gives the largest c with sustained chatter, the largest c
with any chatter (sustained or decaying), and the smallest c from which on the grid every
case is stable. Writes paper_diff_damping.png, damping_heavy.parquet and summary.json.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from valve_twin.studies.defaults import DEFAULT_DURATION
from valve_twin.studies.outputs import write_rows, write_summary

MASSES_KG = (6.8768e-4, 0.0205, 0.0305)       # the baseline and Tab. 1's two heaviest
FLOWS_LPM = (100.0, 500.0)
DAMPINGS = (1.0, 10.0, 25.0, 50.0, 60.0, 75.0, 100.0, 150.0, 200.0, 250.0, 300.0, 400.0)
QUICK_MASSES_KG = (0.0205,)
QUICK_FLOWS_LPM = (500.0,)
QUICK_DAMPINGS = (10.0, 100.0, 400.0)
CHATTER = ('unstable', 'transient_chatter')


def damping_case(mass: float, damping: float, q_lpm: float,
                 duration: float = DEFAULT_DURATION) -> dict[str, Any]:
    """One run from rest: mass [kg], damping c [N s/m], flow [L/min]; case_metrics'
    figures (class, rebounds, dominant frequency [Hz], first time at the stop [s])."""
    from valve_twin.studies.case_metrics import run_case
    row = run_case({'mass': mass, 'damping': damping}, q_lpm, duration=duration)
    return {'mass': mass, 'damping': damping, 'q_lpm': q_lpm, 'class': row['class'],
            'motion': row['motion'], 'dominant_hz': row['dominant_hz'],
            'amplitude': row['amplitude'], 'rebounds': row['rebounds'],
            't_first_stop': row['t_first_stop'], 'steps': row['steps']}


def thresholds(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per (mass, flow): largest c [N s/m] with sustained chatter, with any chatter, and
    the smallest c above which every grid value is stable (None where there is none)."""
    out = []
    for m in sorted({r['mass'] for r in rows}):
        for q in sorted({r['q_lpm'] for r in rows}):
            sel = sorted((r for r in rows if r['mass'] == m and r['q_lpm'] == q),
                         key=lambda r: r['damping'])
            if not sel:
                continue
            sustained = [r['damping'] for r in sel if r['class'] == 'unstable']
            chatter = [r['damping'] for r in sel if r['class'] in CHATTER]
            quiet_from = None
            for i, r in enumerate(sel):
                if all(s['class'] == 'stable' for s in sel[i:]):
                    quiet_from = r['damping']
                    break
            out.append({'mass': m, 'q_lpm': q,
                        'max_c_sustained': max(sustained) if sustained else None,
                        'max_c_any_chatter': max(chatter) if chatter else None,
                        'stable_from_c': quiet_from})
    return out


def plot(rows: list[dict[str, Any]], path: Path) -> Path:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np
    masses = sorted({r['mass'] for r in rows})
    flows = sorted({r['q_lpm'] for r in rows})
    cs = sorted({r['damping'] for r in rows})
    colour = {'stable': 0, 'transient_chatter': 1, 'unstable': 2}
    cmap = matplotlib.colors.ListedColormap(['#7fbf7f', '#f2c46d', '#e07060'])
    labels = [f'm = {m:g} kg, {q:g} L/min' for m in masses for q in flows]
    grid = np.zeros((len(labels), len(cs)))
    fig, ax = plt.subplots(figsize=(9, 0.6 * len(labels) + 1.6), constrained_layout=True)
    for r in rows:
        i = masses.index(r['mass']) * len(flows) + flows.index(r['q_lpm'])
        j = cs.index(r['damping'])
        grid[i, j] = colour[r['class']]
        ax.text(j, i, str(r['rebounds']), ha='center', va='center', fontsize=7)
    ax.imshow(grid, cmap=cmap, vmin=0, vmax=2, aspect='auto')
    ax.set_xticks(range(len(cs)), [f'{c:g}' for c in cs])
    ax.set_yticks(range(len(labels)), labels)
    ax.set_xlabel('damping c [N s/m]')
    handles = [matplotlib.patches.Patch(color=cmap(v), label=k.replace('_', ' '))
               for k, v in colour.items()]
    ax.legend(handles=handles, loc='upper center', bbox_to_anchor=(0.5, -0.25), ncol=3,
              fontsize=8)
    ax.set_title('Chatter against damping (text: rebounds from the upper stop in 0.2 s)',
                 fontsize=9)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def run_study(out: Path, *, quick: bool = False, scheduler: str | None = None,
              workers: int | None = None, progress: bool = True) -> dict[str, Any]:
    """Every (mass, flow, c) case in this process; the files and the summary."""
    from tqdm import tqdm
    masses = QUICK_MASSES_KG if quick else MASSES_KG
    flows = QUICK_FLOWS_LPM if quick else FLOWS_LPM
    cs = QUICK_DAMPINGS if quick else DAMPINGS
    duration = 0.05 if quick else DEFAULT_DURATION
    triples = [(m, q, c) for m in masses for q in flows for c in cs]
    rows = [damping_case(m, c, q, duration)
            for m, q, c in tqdm(triples, desc='damping (m, Q, c)', disable=not progress)]
    out.mkdir(parents=True, exist_ok=True)
    files = [str(plot(rows, out / 'paper_diff_damping.png')),
             str(write_rows(rows, out / 'damping_heavy.parquet'))]
    summary = {'study': 'damping-heavy', 'quick': quick, 'duration_s': duration,
               'rows': rows, 'thresholds': thresholds(rows),
               'files': files + [str(out / 'summary.json')]}
    write_summary(summary, out / 'summary.json')
    return summary


if __name__ == '__main__':
    import sys
    target = Path(sys.argv[1] if len(sys.argv) > 1 else 'study_damping-heavy')
    for t in run_study(target, quick='--quick' in sys.argv)['thresholds']:
        print(t)
