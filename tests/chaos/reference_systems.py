"""Standard test systems of chaos theory, as numba-compiled f(t, y) and jac(t, y).

Sources of the published reference values are given where the systems are used
(test_reference_systems.py).
"""

from __future__ import annotations

import numba
import numpy as np

LORENZ_SIGMA, LORENZ_BETA = 10.0, 8.0 / 3.0


@numba.njit
def lorenz28(t, y):
    return np.array([LORENZ_SIGMA * (y[1] - y[0]), y[0] * (28.0 - y[2]) - y[1],
                     y[0] * y[1] - LORENZ_BETA * y[2]])


@numba.njit
def lorenz28_jac(t, y):
    return np.array([[-LORENZ_SIGMA, LORENZ_SIGMA, 0.0], [28.0 - y[2], -1.0, -y[0]],
                     [y[1], y[0], -LORENZ_BETA]])


@numba.njit
def lorenz10(t, y):
    return np.array([LORENZ_SIGMA * (y[1] - y[0]), y[0] * (10.0 - y[2]) - y[1],
                     y[0] * y[1] - LORENZ_BETA * y[2]])


@numba.njit
def lorenz10_jac(t, y):
    return np.array([[-LORENZ_SIGMA, LORENZ_SIGMA, 0.0], [10.0 - y[2], -1.0, -y[0]],
                     [y[1], y[0], -LORENZ_BETA]])


STUART_LANDAU_OMEGA = 2.0


@numba.njit
def stuart_landau(t, y):
    """Hopf normal form: the unit circle is a stable limit cycle, exponents (0, -2)."""
    r2 = y[0] * y[0] + y[1] * y[1]
    w = STUART_LANDAU_OMEGA
    return np.array([y[0] - w * y[1] - y[0] * r2, w * y[0] + y[1] - y[1] * r2])


@numba.njit
def stuart_landau_jac(t, y):
    x, v = y[0], y[1]
    w = STUART_LANDAU_OMEGA
    return np.array([[1.0 - 3.0 * x * x - v * v, -w - 2.0 * x * v],
                     [w - 2.0 * x * v, 1.0 - x * x - 3.0 * v * v]])


@numba.njit
def henon_heiles(t, s):
    """H = (px^2 + py^2)/2 + (x^2 + y^2)/2 + x^2 y - y^3/3; state (x, y, px, py)."""
    x, y = s[0], s[1]
    return np.array([s[2], s[3], -x - 2.0 * x * y, -y - x * x + y * y])


@numba.njit
def henon_heiles_jac(t, s):
    x, y = s[0], s[1]
    return np.array([[0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0],
                     [-1.0 - 2.0 * y, -2.0 * x, 0.0, 0.0], [-2.0 * x, -1.0 + 2.0 * y, 0.0, 0.0]])


def henon_heiles_energy(s) -> float:
    x, y, px, py = s
    return 0.5 * (px * px + py * py) + 0.5 * (x * x + y * y) + x * x * y - y ** 3 / 3.0


def henon_heiles_state(y: float, *, px: float | None = None, py: float | None = None,
                       energy: float = 0.125) -> np.ndarray:
    """(0, y, px, py) on the energy surface: the missing momentum from the energy."""
    rest = 2.0 * energy - y * y + 2.0 * y ** 3 / 3.0
    if px is None:
        px = float(np.sqrt(rest - py * py))
    else:
        py = float(np.sqrt(rest - px * px))
    return np.array([0.0, y, px, py])
