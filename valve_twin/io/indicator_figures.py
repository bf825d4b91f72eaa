"""Paper-style figures of the chaos indicators (matplotlib, headless Agg backend).

Figs. 3C-7a/3C-7aa of the paper: the Lyapunov exponents against time on log-log axes
(|lambda_i|, negative ones dashed) and SALI against time on a log axis.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def plot_indicators(times, history, sali_t, sali_values, out_dir: str | Path, *,
                    title: str = '') -> list[Path]:
    """Write lyapunov.png and sali.png into out_dir; returns their paths."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = []
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    for i in range(history.shape[1]):
        lam = history[:, i]
        style = '-' if lam[-1] >= 0 else '--'
        ax.loglog(times, np.abs(lam), style, lw=1.0,
                  label=f'|lambda_{i + 1}|, final {lam[-1]:.4g} 1/s')
    ax.set(xlabel='t - t_transient [s]', ylabel='|lambda_i| [1/s]',
           title=title or 'Lyapunov exponents')
    ax.grid(alpha=0.3, which='both')
    ax.legend(fontsize=8)
    path = out / 'lyapunov.png'
    fig.savefig(path, dpi=120)
    plt.close(fig)
    files.append(path)
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    ax.semilogy(sali_t, sali_values, lw=1.0)
    ax.axhline(1e-12, color='0.5', ls=':', lw=0.8, label="paper's chaos threshold 1e-12")
    ax.set(xlabel='t - t_transient [s]', ylabel='SALI', title=title or 'SALI')
    ax.grid(alpha=0.3, which='both')
    ax.legend(fontsize=8)
    path = out / 'sali.png'
    fig.savefig(path, dpi=120)
    plt.close(fig)
    files.append(path)
    return files
