"""Lyapunov spectrum and SALI reproduce published values of standard systems.

References:
- Lorenz (sigma 10, rho 28, beta 8/3): exponents 0.9056, 0, -14.5723 — J. C. Sprott,
  Chaos and Time-Series Analysis (Oxford UP, 2003), Table of Lyapunov exponents, and
  his "Lyapunov exponent spectra" notes; the sum is -(sigma + 1 + beta) exactly.
- Stable fixed point (Lorenz, rho 10, at C+): the exponents are the real parts of the
  Jacobian's eigenvalues there (Oseledets; e.g. Ott, Chaos in Dynamical Systems, 2002).
- Limit cycle: the Hopf normal form (Stuart-Landau) r' = r (1 - r^2) has the unit
  circle as a stable cycle with exponents 0 and -2 (Strogatz, Nonlinear Dynamics and
  Chaos, Sec. 8.2, radial linearisation d/dr (r - r^3) = -2 at r = 1).
- Hamiltonian: Henon-Heiles at E = 1/8, the ordered orbit (x, y, py) = (0, 0.55, 0) and
  the chaotic orbit (x, y, px) = (0, -0.016, 0.49974) of Skokos, J. Phys. A 34, 10029
  (2001), Figs. 1-2: SALI stays of order 0.1-1 on the first and falls exponentially on
  the second; the chaotic orbit's lambda_1 ~ 0.04 (ibid.).
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.chaos import reference_systems as rs
from valve_twin.chaos import finite_time_exponents, largest_exponent, lyapunov_spectrum, sali


@pytest.fixture(scope='module')
def lorenz():
    return lyapunov_spectrum(rs.lorenz28, rs.lorenz28_jac, [1.0, 1.0, 1.0], 1000.0,
                             t_transient=20.0, renorm_dt=0.5, rtol=1e-7)


def test_lorenz_spectrum_matches_sprott(lorenz):
    """The largest exponent within 1 % of the published value (Sprott's 0.9056)."""
    assert lorenz.exponents[0] == pytest.approx(0.9056, rel=0.01)
    assert lorenz.exponents[2] == pytest.approx(-14.5723, rel=0.01)
    assert abs(lorenz.exponents[1]) < 0.005


def test_lorenz_sum_equals_jacobian_trace_average(lorenz):
    exact = -(rs.LORENZ_SIGMA + 1.0 + rs.LORENZ_BETA)
    assert lorenz.trace_average[-1] == pytest.approx(exact, rel=1e-9)
    assert lorenz.history.sum(axis=1) == pytest.approx(lorenz.trace_average, rel=1e-6)


def test_lorenz_history_converges(lorenz):
    assert lorenz.times[-1] == pytest.approx(1000.0, abs=0.5)
    early, late = lorenz.history[len(lorenz.times) // 10, 0], lorenz.history[-1, 0]
    assert abs(late - 0.9056) < abs(early - 0.9056) + 0.02


def test_finite_time_exponents_average_to_the_exponent(lorenz):
    t_end, fte = finite_time_exponents(lorenz, 20.0)
    assert len(t_end) == 50
    assert fte[:, 0].mean() == pytest.approx(lorenz.exponents[0], abs=0.05)
    assert fte[:, 0].std() > 0.01          # finite-time values fluctuate (Sprott: ~0.1)


def test_largest_exponent_alone_agrees(lorenz):
    lam = largest_exponent(rs.lorenz28, rs.lorenz28_jac, [1.0, 1.0, 1.0], 1000.0,
                           t_transient=20.0, renorm_dt=0.5, rtol=1e-7)
    assert lam == pytest.approx(0.9056, rel=0.01)


def test_stable_fixed_point_exponents_are_eigenvalue_real_parts():
    c = np.sqrt(rs.LORENZ_BETA * 9.0)
    y_eq = np.array([c, c, 9.0])
    assert np.abs(rs.lorenz10(0.0, y_eq)).max() < 1e-12
    expected = np.sort(np.linalg.eigvals(rs.lorenz10_jac(0.0, y_eq)).real)[::-1]
    result = lyapunov_spectrum(rs.lorenz10, rs.lorenz10_jac, y_eq + 0.5, 100.0,
                               t_transient=50.0, renorm_dt=0.5)
    assert result.exponents == pytest.approx(expected, abs=0.02)


def test_limit_cycle_exponents_zero_and_minus_two():
    result = lyapunov_spectrum(rs.stuart_landau, rs.stuart_landau_jac, [0.5, 0.0], 200.0,
                               t_transient=10.0, renorm_dt=0.5)
    assert result.exponents == pytest.approx([0.0, -2.0], abs=1e-3)


def test_sali_decays_on_a_dissipative_limit_cycle_at_the_spectral_gap():
    """The pitfall of docs/indicators.md: SALI -> 0 on a periodic attractor, rate l1 - l2."""
    result = sali(rs.stuart_landau, rs.stuart_landau_jac, [0.5, 0.0], 20.0,
                  t_transient=10.0, renorm_dt=0.1)
    assert result.minimum < 1e-8
    assert result.decay_rate() == pytest.approx(2.0, rel=0.1)


def test_sali_does_not_decay_at_a_stable_focus():
    c = np.sqrt(rs.LORENZ_BETA * 9.0)
    result = sali(rs.lorenz10, rs.lorenz10_jac, np.array([c, c, 9.0]) + 0.5, 60.0,
                  t_transient=40.0, renorm_dt=0.5)
    assert result.minimum > 1e-3


@pytest.fixture(scope='module')
def henon_heiles_orbits():
    ordered = rs.henon_heiles_state(0.55, py=0.0)
    chaotic = rs.henon_heiles_state(-0.016, px=0.49974)
    for state in (ordered, chaotic):
        assert rs.henon_heiles_energy(state) == pytest.approx(0.125, abs=1e-12)
    return ordered, chaotic


def test_sali_separates_ordered_and_chaotic_henon_heiles_orbits(henon_heiles_orbits):
    ordered, chaotic = henon_heiles_orbits
    s_ord = sali(rs.henon_heiles, rs.henon_heiles_jac, ordered, 1000.0, rtol=1e-9)
    s_cha = sali(rs.henon_heiles, rs.henon_heiles_jac, chaotic, 1000.0, rtol=1e-9)
    assert s_ord.minimum > 0.05
    assert s_cha.final < 1e-8
    assert s_cha.values[:100].min() > 1e-4       # it falls over time, not at once


def test_henon_heiles_chaotic_orbit_exponents(henon_heiles_orbits):
    _, chaotic = henon_heiles_orbits
    result = lyapunov_spectrum(rs.henon_heiles, rs.henon_heiles_jac, chaotic, 1000.0,
                               rtol=1e-9)
    lam = result.exponents
    assert 0.02 < lam[0] < 0.07
    assert lam.sum() == pytest.approx(0.0, abs=1e-9)      # volume-preserving
    assert lam[3] == pytest.approx(-lam[0], abs=2e-3)     # symplectic pairs
    assert abs(lam[1]) < 0.01 and abs(lam[2]) < 0.01


def test_python_callables_run_without_numba():
    """A callable numba cannot compile still works (slowly), with a warning."""
    calls = []

    def f(t, y):
        calls.append(t)                                  # a Python list: not compilable
        return np.array([-y[0], -2.0 * y[1]])

    def jac(t, y):
        return np.array([[-1.0, 0.0], [0.0, -2.0]])

    with pytest.warns(RuntimeWarning, match='running it as Python'):
        result = lyapunov_spectrum(f, jac, [1.0, 1.0], 10.0, t_transient=5.0, renorm_dt=0.5)
    assert result.exponents == pytest.approx([-1.0, -2.0], abs=0.01)
    assert calls


def test_bad_callables_fail_clearly():
    with pytest.raises(ValueError, match='shape'):
        lyapunov_spectrum(rs.lorenz28, rs.stuart_landau_jac, [1.0, 1.0, 1.0], 1.0)
    with pytest.raises(ValueError, match='renorm_dt'):
        lyapunov_spectrum(rs.lorenz28, rs.lorenz28_jac, [1.0, 1.0, 1.0], 1.0, renorm_dt=2.0)
