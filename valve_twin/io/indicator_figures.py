"""Paper-style figures of the chaos indicators (matplotlib, headless Agg backend).

Figs. 3C-7a/3C-7aa of the paper: the Lyapunov exponents against time on log-log axes
(|lambda_i|, negative ones dashed) and SALI against time on a log axis.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _finish(fig, ax, path: Path) -> Path:
    import matplotlib.pyplot as plt
    ax.grid(alpha=0.3, which='both')
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_indicators(times, history, sali_t, sali_values, out_dir: str | Path, *,
                    title: str = '') -> list[Path]:
    """Write lyapunov.png and sali.png into out_dir; returns their paths.

    times [s] (m,), history [1/s] (m, k): running exponents; sali_t [s], sali_values.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    for i in range(history.shape[1]):
        lam = history[:, i]
        ax.loglog(times, np.abs(lam), '-' if lam[-1] >= 0 else '--', lw=1.0,
                  label=f'|lambda_{i + 1}|, final {lam[-1]:.4g} 1/s')
    ax.set(xlabel='t [s]', ylabel='|lambda_i| [1/s]', title=title or 'Lyapunov exponents')
    files = [_finish(fig, ax, out / 'lyapunov.png')]
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    ax.semilogy(sali_t, sali_values, lw=1.0)
    ax.axhline(1e-12, color='0.5', ls=':', lw=0.8, label="paper's chaos threshold 1e-12")
    ax.set(xlabel='t - t_transient [s]', ylabel='SALI', title=title or 'SALI')
    files.append(_finish(fig, ax, out / 'sali.png'))
    return files
