"""Figures of a calibration (matplotlib, Agg): measured against the calibrated twin over
time, the pressure-flow characteristic, the spectra of a chattering span, the residuals."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from valve_twin.calibrate.calibration import Calibration
from valve_twin.core.params import LPM


def write_figures(cal: Calibration, directory: Path) -> list[Path]:
    """Write time.png, characteristic.png, chatter_spectra.png (when a span chatters) and
    residuals.png into directory; returns their paths."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    rig, f = cal.rig, cal.fit
    tp, pm = rig.series['p']
    p_pred, x_pred, p_mask, x_mask = f.prediction
    off, drift = f.nuisance['p_offset'][0], f.nuisance['p_drift'][0]
    p_corr = pm - off - drift * tp
    tq, qm = rig.series['q']
    has_x = x_pred is not None
    out = []

    rows = 3 if has_x else 2
    fig, axes = plt.subplots(rows, 1, figsize=(11, 2.6 * rows), sharex=True)
    axes[0].plot(tq, qm / LPM, lw=0.6, color='0.3')
    axes[0].set_ylabel('flow Q [L/min]')
    axes[1].plot(tp, p_corr / 1e5, lw=0.4, color='tab:blue',
                 label='measured (offset, drift removed)')
    axes[1].plot(tp, np.where(p_mask, p_pred, np.nan) / 1e5, lw=0.8, color='tab:orange',
                 label='calibrated twin (compared)')
    axes[1].set_ylabel('pressure p [bar]')
    if has_x:
        tx, xm = rig.series['x']
        axes[2].plot(tx, (xm - f.nuisance['x_offset'][0]) * 1e3, lw=0.4, color='tab:blue')
        axes[2].plot(tx, np.where(x_mask, x_pred, np.nan) * 1e3, lw=0.8, color='tab:orange')
        axes[2].set_ylabel('lift x [mm]')
    for ax in axes:
        for a, b in cal.layout.chatter:
            ax.axvspan(a, b, color='tab:red', alpha=0.08)
    axes[1].legend(loc='upper right', fontsize=8)
    axes[-1].set_xlabel('time [s] (red: chattering, not fitted)')
    fig.suptitle('Measured valve and calibrated twin')
    fig.tight_layout()
    out.append(_save(fig, directory / 'time.png', plt))

    from valve_twin.core.equilibria import primary_equilibrium, solve_equilibria
    from valve_twin.core.model import ValveModel
    q_m = np.interp(tp, tq, qm)
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    ax.plot(q_m[p_mask] / LPM, p_corr[p_mask] / 1e5, '.', ms=1, alpha=0.3, color='tab:blue',
            label='measured (compared samples)')
    model = ValveModel(cal.params)
    grid = np.linspace(0.0, max(float(np.max(qm)), LPM), 120)
    eq = [primary_equilibrium(solve_equilibria(model, q)) for q in grid]
    ax.plot(grid / LPM, [np.nan if e is None else e.p / 1e5 for e in eq], color='tab:orange',
            label='twin: stable equilibrium')
    ax.set_xlabel('flow Q [L/min]')
    ax.set_ylabel('pressure p [bar]')
    ax.set_title('Pressure-flow characteristic')
    ax.legend(fontsize=8)
    fig.tight_layout()
    out.append(_save(fig, directory / 'characteristic.png', plt))

    spans = cal.held_out.get('spans', [])
    if spans:
        from valve_twin.calibrate.calibration import span_twin, spectrum
        a, b = spans[0]['span_s']
        rate = rig.rates['p']
        p_twin, mask = span_twin(cal.params, cal.layout, tp, a, b)
        fig, ax = plt.subplots(figsize=(6.5, 4.5))
        for name, p, color in (('measured', pm[mask], 'tab:blue'),
                               ('calibrated twin', p_twin[mask], 'tab:orange')):
            fr, pxx = spectrum(p, rate)
            ax.semilogy(fr, pxx, color=color, label=name)
        ax.set_xlabel('frequency [Hz]')
        ax.set_ylabel('pressure PSD [Pa²/Hz]')
        ax.set_title(f'Chattering span {a * 1e3:.0f}-{b * 1e3:.0f} ms (not fitted)')
        ax.legend(fontsize=8)
        fig.tight_layout()
        out.append(_save(fig, directory / 'chatter_spectra.png', plt))

    fig, axes = plt.subplots(rows - 1, 1, figsize=(11, 2.4 * (rows - 1)), squeeze=False)
    axes = axes[:, 0]
    axes[0].plot(tp[p_mask], (p_corr - p_pred)[p_mask] / f.sigma['p'], '.', ms=1)
    axes[0].set_ylabel('pressure residual / std')
    if has_x:
        tx, xm = rig.series['x']
        axes[1].plot(tx[x_mask], (xm - f.nuisance['x_offset'][0] - x_pred)[x_mask]
                     / f.sigma['x'], '.', ms=1)
        axes[1].set_ylabel('lift residual / std')
    axes[-1].set_xlabel('time [s]')
    fig.suptitle('Residuals of the compared samples, in units of their std')
    fig.tight_layout()
    out.append(_save(fig, directory / 'residuals.png', plt))
    return out


def _save(fig, path: Path, plt) -> Path:
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
