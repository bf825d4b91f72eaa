"""Figures of the periodic-orbit, ramp, basin and exponent analyses (matplotlib, Agg).

Pure module; matplotlib is imported when a figure is drawn. The studies `floquet`,
`ramps`, `basins` and `exponent-bands` (`valve_twin.studies.*_study`) draw them. Axes in
L/min, um, kPa, 1/s.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from valve_twin.analysis.basins import BasinMap
from valve_twin.analysis.exponent_bands import ExponentBand
from valve_twin.analysis.floquet import PeriodicOrbit
from valve_twin.analysis.ramps import RampDiagram
from valve_twin.core.model import si_to_lpm


MULTIPLIER_AXIS = 3.5
"""Multiplier axis limit of `plot_orbit_family` where larger values would squash it."""


def _pyplot():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def plot_orbit_family(family: list[PeriodicOrbit], path: Path, title: str = '') -> None:
    """Leading nontrivial multiplier and lift range of each orbit against flow (the
    multiplier axis clipped to +-MULTIPLIER_AXIS)."""
    plt = _pyplot()
    q = np.array([si_to_lpm(o.q) for o in family])
    lead = np.array([o.nontrivial_multipliers[0] for o in family])
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    ax1.plot(q, lead.real, '.', ms=3, label='leading nontrivial multiplier (real part)')
    ax1.plot(q, np.abs(lead), '-', lw=0.8, label='its modulus')
    for level in (-1.0, 1.0):
        ax1.axhline(level, color='k', lw=0.6, ls='--')
    if np.abs(lead).max() > MULTIPLIER_AXIS:                  # keep -1 and 1 readable
        ax1.set_ylim(-MULTIPLIER_AXIS, MULTIPLIER_AXIS)
    ax1.set_ylabel('multiplier [-]')
    ax1.legend(fontsize=8)
    ax1.set_title(title)
    ax2.plot(q, [o.x_max * 1e6 for o in family], '.', ms=3, label='highest lift')
    ax2.plot(q, [o.x_min * 1e6 for o in family], '.', ms=3, label='lowest lift')
    ax2.axhline(0.0, color='k', lw=0.6)
    ax2.set_xlabel('flow [L/min]')
    ax2.set_ylabel('lift [um]')
    ax2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_ramps(pairs: list[tuple[str, RampDiagram, RampDiagram]], path: Path) -> None:
    """One panel per (title, rising, falling): lift maxima and minima against flow, and
    the lift itself over the windows that do not oscillate."""
    plt = _pyplot()
    fig, axes = plt.subplots(len(pairs), 1, figsize=(7, 3 * len(pairs)), squeeze=False)
    for ax, (title, up, down) in zip(axes[:, 0], pairs, strict=True):
        for ramp, colour, name in ((up, 'tab:blue', 'rising'), (down, 'tab:red', 'falling')):
            ax.plot(si_to_lpm(ramp.q_max), ramp.x_max * 1e3, '.', ms=1.5, color=colour,
                    label=f'{name}: maxima')
            ax.plot(si_to_lpm(ramp.q_min), ramp.x_min * 1e3, '.', ms=1.5, color=colour,
                    alpha=0.4)
            quiet = np.where(ramp.oscillating, np.nan, 0.5 * (ramp.x_low + ramp.x_high))
            ax.plot(si_to_lpm(ramp.q_window), quiet * 1e3, '-', lw=0.8, color=colour,
                    label=f'{name}: lift where it does not oscillate')
        ax.set_title(title, fontsize=9)
        ax.set_ylabel('lift [mm]')
        ax.legend(fontsize=7, markerscale=6)
    axes[-1, 0].set_xlabel('flow [L/min]')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_basins(maps: list[tuple[str, BasinMap]], path: Path, ncols: int = 3) -> None:
    """Class maps over (x0, p0) or (x0, v0): chatter dark, settled light."""
    plt = _pyplot()
    nrows = -(-len(maps) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.3 * ncols, 2.8 * nrows),
                             squeeze=False)
    for ax, (title, b) in zip(axes.ravel(), maps, strict=False):
        second, label = ((b.values * 1e-3, 'p0 [kPa], v0 = 0') if b.axis == 'p' else
                         (b.values, f'v0 [m/s], p0 = {b.fixed * 1e-3:.1f} kPa'))
        ax.pcolormesh(b.x0 * 1e6, second, b.classes, cmap='Greys', vmin=0, vmax=1.4,
                      shading='nearest')
        ax.set_title(f'{title}: chatter {100 * b.chatter_fraction:.0f} %', fontsize=8)
        ax.set_xlabel('x0 [um]')
        ax.set_ylabel(label, fontsize=8)
    for ax in axes.ravel()[len(maps):]:
        ax.axis('off')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_bands(rows: list[tuple[str, list[ExponentBand]]], path: Path) -> None:
    """Members and 95 % band of lambda_1 per case and renormalisation interval."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ticks, names = [], []
    for i, (title, bands) in enumerate(rows):
        for j, band in enumerate(bands):
            pos = i * (len(bands) + 1) + j
            ax.plot(np.full(band.members.size, pos), band.members, '.', color='0.6', ms=4)
            ax.errorbar(pos, band.mean, yerr=band.half_width, fmt='o', color='tab:red',
                        capsize=3, ms=4)
            ticks.append(pos)
            names.append(f'{title}\n{band.renorm_dt * 1e6:.0f} us')
    ax.set_xticks(ticks, names, fontsize=6)
    ax.set_ylabel('lambda_1 [1/s]')
    ax.axhline(0.0, color='k', lw=0.6)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
