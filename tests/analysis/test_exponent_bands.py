"""The largest Lyapunov exponent over an ensemble, with its confidence band, and its
independence of the renormalisation interval; a periodic cell's exponent against its
Floquet multipliers."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from valve_twin.analysis.exponent_bands import (attractor_states, bands_agree, ExponentBand,
                                                exponent_band, largest_exponent_from,
                                                renormalisation_check)
from valve_twin.analysis.floquet import orbit_from_run
from valve_twin.core.model import lpm_to_si, ValveModel
from valve_twin.core.params import ValveParams


def test_band_is_the_student_t_interval_of_the_mean():
    band = ExponentBand(q=1e-4, renorm_dt=1e-5, t_total=0.01,
                        members=np.array([1.0, 2.0, 3.0, 4.0]))
    lo, hi = stats.t.interval(0.95, 3, loc=2.5, scale=stats.sem([1.0, 2.0, 3.0, 4.0]))
    assert band.band == pytest.approx((lo, hi), rel=1e-12)
    assert band.spread == (1.0, 4.0)
    assert ExponentBand(1e-4, 1e-5, 0.01, np.array([2.0])).half_width == np.inf


def test_bands_agree_within_their_combined_half_widths():
    a = ExponentBand(1e-4, 1e-5, 0.01, np.array([9.0, 10.0, 11.0]))
    b = ExponentBand(1e-4, 2e-5, 0.01, np.array([10.0, 11.0, 12.0]))
    c = ExponentBand(1e-4, 5e-5, 0.01, np.array([30.0, 31.0, 32.0]))
    assert bands_agree([a, b])
    assert not bands_agree([a, b, c])


def test_pretension_cell_at_10_lpm_is_chaotic_whatever_the_renormalisation_interval():
    """F0 = 30 N at 10 L/min: lambda_1 > 0 with its whole band, the same for two
    renormalisation intervals (short runs: the band is wide, but clear of zero)."""
    model = ValveModel(ValveParams().replace(pretension=30.0))
    bands = renormalisation_check(model, 10.0, (2e-5, 5e-5), members=4, t_total=0.01)
    for band in bands:
        assert band.members.size == 4
        assert band.band[0] > 0.0
        assert 1000.0 < band.mean < 4000.0
    assert bands_agree(bands)


def test_the_ensemble_starts_on_distinct_states_of_the_attractor():
    model = ValveModel(ValveParams().replace(pretension=30.0))
    states = attractor_states(model, lpm_to_si(10.0), 3)
    assert states.shape == (3, 3)
    assert np.unique(states[:, 0]).size == 3
    assert np.all(states[:, 2] > 0.0)


def test_periodic_cell_exponents_are_its_floquet_exponents():
    """The 0.0305 kg chatter cycle at 100 L/min (periodic, through both stops): from a
    point on the shot orbit Benettin's method gives lambda_1 ~ 0 (the trivial multiplier)
    and lambda_2 = ln |mu_2| / T, the leading nontrivial Floquet exponent."""
    from valve_twin.chaos.lyapunov import lyapunov_spectrum_of
    from valve_twin.core.flow_input import constant_flow
    from valve_twin.integrate.valve_tangent import valve_tangent_system
    params = ValveParams().replace(mass=0.0305)
    model = ValveModel(params)
    q = lpm_to_si(100.0)
    orbit = orbit_from_run(model, q, (0.0, 0.0, 0.0), 0.2, level=0.5 * params.stroke)
    assert orbit.stable
    system = valve_tangent_system(model, constant_flow(q), rtol=1e-9)
    result = lyapunov_spectrum_of(system, orbit.y0, 60 * orbit.period, t_transient=1e-3,
                                  renorm_dt=2e-5, n_exponents=2, rtol=1e-9)
    lam_1, lam_2 = result.exponents
    assert abs(lam_1 * orbit.period) < 0.01
    assert lam_2 == pytest.approx(orbit.floquet_exponents[0], rel=0.03)
    one = largest_exponent_from(model, q, orbit.y0, 20 * orbit.period, renorm_dt=2e-5)
    assert abs(one * orbit.period) < 0.02


def test_exponent_band_takes_given_states():
    model = ValveModel(ValveParams().replace(pretension=30.0))
    states = attractor_states(model, lpm_to_si(10.0), 2)
    band = exponent_band(model, 10.0, states=states, t_total=0.005)
    assert band.members.size == 2 and np.isfinite(band.members).all()
