"""The steps' shared dense output: evaluation and restriction of the power form."""

from __future__ import annotations

import numpy as np
import pytest

from valve_twin.integrate.dense import dense_eval, dense_restrict, N_ROWS


def _poly(y0, coeffs, theta):
    return y0 + sum(c * theta ** (k + 1) for k, c in enumerate(coeffs))


@pytest.mark.parametrize('theta', [1e-3, 0.37, 1.0, 1.004])
def test_restriction_is_the_same_polynomial_on_the_shorter_interval(theta):
    """The part t0 -> t0 + theta h (theta > 1: a continuation) evaluated at s equals the
    whole step's polynomial at theta s, and its end state is y(theta)."""
    rng = np.random.default_rng(7)
    y0 = rng.normal(size=3)
    dense = rng.normal(size=(N_ROWS, 3))
    y1 = y0 + dense.sum(axis=0)
    part, part_y1 = dense.copy(), y1.copy()
    dense_restrict(y0, part_y1, part, theta)
    np.testing.assert_allclose(part_y1, _poly(y0, dense, theta), rtol=1e-13, atol=1e-13)
    out_whole, out_part = np.empty(3), np.empty(3)
    for s in (0.0, 0.25, 0.5, 0.9, 1.0):
        dense_eval(y0, dense, theta * s, out_whole)
        dense_eval(y0, part, s, out_part)
        np.testing.assert_allclose(out_part, out_whole, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(out_whole, _poly(y0, dense, theta * s), rtol=1e-13,
                                   atol=1e-13)
