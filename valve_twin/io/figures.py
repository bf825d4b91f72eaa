"""Figures of a simulated run (matplotlib, headless Agg backend)."""

from __future__ import annotations

from pathlib import Path

from valve_twin.integrate.trajectory import Trajectory


def plot_trajectory(traj: Trajectory, path: str | Path, *, title: str = '',
                    lift_max: float | None = None) -> Path:
    """x, v, p against time and the x-p phase plane, as a PNG at path."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    t_ms = traj.t * 1e3
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), constrained_layout=True)
    (ax_x, ax_phase), (ax_v, ax_p) = axes
    ax_x.plot(t_ms, traj.x * 1e3, lw=0.8)
    if lift_max is not None:
        ax_x.axhline(lift_max * 1e3, color='0.5', ls='--', lw=0.8, label='upper stop')
        ax_x.legend(loc='lower right')
    ax_x.set(xlabel='t [ms]', ylabel='lift x [mm]', title='displacement')
    ax_v.plot(t_ms, traj.v, lw=0.8, color='tab:orange')
    ax_v.set(xlabel='t [ms]', ylabel='velocity v [m/s]', title='velocity')
    ax_p.plot(t_ms, traj.p * 1e-5, lw=0.8, color='tab:red')
    ax_p.set(xlabel='t [ms]', ylabel='pressure p [bar]', title='upstream pressure')
    ax_phase.plot(traj.x * 1e3, traj.p * 1e-5, lw=0.6, color='tab:green')
    ax_phase.plot(traj.x[-1] * 1e3, traj.p[-1] * 1e-5, 'ko', ms=4, label='final state')
    ax_phase.set(xlabel='lift x [mm]', ylabel='pressure p [bar]', title='phase plane x-p')
    ax_phase.legend(loc='upper right')
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
