"""The analysis figures draw from their result objects (Agg, no display)."""

from __future__ import annotations

import numpy as np

from valve_twin.analysis.basins import BasinMap
from valve_twin.analysis.exponent_bands import ExponentBand
from valve_twin.analysis.figures import (plot_bands, plot_basins, plot_orbit_family,
                                         plot_ramps)
from valve_twin.analysis.floquet import PeriodicOrbit
from valve_twin.analysis.ramps import RampDiagram


def _orbit(q, mu):
    mult = np.array([1.0, mu, 1e-6])
    return PeriodicOrbit(q=q, y0=np.array([1e-4, 0.0, 1e5]), period=5e-4,
                         monodromy=np.eye(3), multipliers=mult, closure=1e-12,
                         iterations=2, x_min=-1e-7, x_max=3e-4, touches_seat=True,
                         touches_upper=False)


def _ramp(q0, q1):
    q = np.linspace(q0, q1, 10)
    x = np.linspace(1e-4, 1e-3, 10)
    return RampDiagram(q_start=q0, q_end=q1, hold=0.0, duration=1.0, q_max=q, x_max=x,
                       q_min=q, x_min=x - 1e-4, q_window=q, x_low=x - 1e-4, x_high=x,
                       swing=np.full(10, 1e-4), maxima=np.full(10, 3), stroke=1.7e-3)


def test_every_figure_is_written(tmp_path):
    plot_orbit_family([_orbit(5e-4, 0.5), _orbit(6e-4, -0.8)], tmp_path / 'f.png', 'orbits')
    plot_ramps([('ramp', _ramp(1e-4, 5e-3), _ramp(5e-3, 1e-4))], tmp_path / 'r.png')
    classes = np.zeros((3, 4), dtype=np.int8)
    classes[:, 0] = 1
    basin = BasinMap(q=1e-3, x0=np.linspace(0, 1e-4, 4), values=np.linspace(0, 1e5, 3),
                     axis='p', fixed=0.0, classes=classes, labels=np.full((3, 4), 'stable'),
                     duration=0.1)
    other = BasinMap(q=1e-3, x0=np.linspace(0, 1e-4, 4), values=np.linspace(-3, 3, 3),
                     axis='v', fixed=2e4, classes=classes, labels=np.full((3, 4), 'stable'),
                     duration=0.1)
    plot_basins([('a', basin), ('b', other)], tmp_path / 'b.png', ncols=3)
    band = ExponentBand(q=1e-4, renorm_dt=2e-5, t_total=0.01,
                        members=np.array([2000.0, 2300.0, 2500.0]))
    plot_bands([('F0', [band, band])], tmp_path / 'e.png')
    for name in ('f', 'r', 'b', 'e'):
        assert (tmp_path / f'{name}.png').stat().st_size > 5000
