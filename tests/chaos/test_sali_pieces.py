"""SALI's pieces against values known in closed form.

- sali_index(u1, u2) = min(|u1 + u2|, |u1 - u2|) = 2 sin(theta / 2) for unit vectors at
  an angle theta <= 90 deg: sqrt(2) for orthogonal vectors, 0 for (anti)parallel ones
  (Skokos 2001, J. Phys. A 34, 10029, Sec. 2).
- A linear diagonal system keeps the deviation vectors on its axes: SALI stays sqrt(2).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from valve_twin.chaos.sali import SALI_FLOOR, SaliResult, sali, sali_index


def test_sali_of_orthogonal_unit_vectors_is_sqrt_2():
    assert sali_index(np.array([1.0, 0.0]), np.array([0.0, 1.0])) == pytest.approx(
        math.sqrt(2.0), abs=1e-15)


@pytest.mark.parametrize('theta_deg', [10.0, 45.0, 80.0, 100.0, 170.0])
def test_sali_is_twice_the_sine_of_half_the_smaller_angle(theta_deg):
    theta = math.radians(theta_deg)
    u1, u2 = np.array([1.0, 0.0, 0.0]), np.array([math.cos(theta), math.sin(theta), 0.0])
    smaller = min(theta, math.pi - theta)
    assert sali_index(u1, u2) == pytest.approx(2.0 * math.sin(0.5 * smaller), rel=1e-12)


def test_parallel_and_antiparallel_vectors_have_sali_zero():
    u = np.array([0.6, 0.8])
    assert sali_index(u, u) == 0.0
    assert sali_index(u, -u) == 0.0


def test_decay_rate_is_the_slope_of_ln_sali_over_the_last_part():
    t = np.linspace(0.0, 10.0, 101)
    # ln SALI falls at 1/s until t = 5, then at 3/s
    values = np.exp(np.where(t < 5.0, -t, -5.0 - 3.0 * (t - 5.0)))
    result = SaliResult(times=t, values=values, floor_reached_at=None, steps=0)
    assert result.decay_rate() == pytest.approx(3.0, rel=1e-9)
    assert result.decay_rate(0.4) == pytest.approx(3.0, rel=1e-9)
    assert result.decay_rate(1.0) == pytest.approx(
        -np.polyfit(t, np.log(values), 1)[0], rel=1e-12)
    assert result.final == pytest.approx(values[-1]) and result.minimum == result.final
    short = SaliResult(times=np.array([0.0, 1.0]), values=np.array([1.0, 0.5]),
                       floor_reached_at=None, steps=0)
    assert math.isnan(short.decay_rate(0.1))        # one point in the last tenth


def diagonal(t, y):
    return np.array([-1.0 * y[0], -3.0 * y[1]])


def diagonal_jac(t, y):
    return np.array([[-1.0, 0.0], [0.0, -3.0]])


def test_a_diagonal_system_keeps_sali_at_sqrt_2():
    result = sali(diagonal, diagonal_jac, [1.0, 1.0], 5.0, renorm_dt=0.5)
    assert result.floor_reached_at is None
    np.testing.assert_allclose(result.values, math.sqrt(2.0), rtol=1e-9)
    # one value per renormalisation, at the end of the step that reaches each 0.5 s target
    targets = np.arange(1, 11) * 0.5
    assert result.times.size == 10
    assert np.all(result.times >= targets) and np.all(result.times < targets + 0.05)


def test_aligned_starting_vectors_stop_at_the_floor_at_once():
    w0 = np.array([[1.0, 1.0], [0.0, 0.0]])
    result = sali(diagonal, diagonal_jac, [1.0, 1.0], 5.0, renorm_dt=0.5, w0=w0)
    assert 0.5 <= result.floor_reached_at < 0.55       # the first renormalisation
    np.testing.assert_array_equal(result.values, [SALI_FLOOR])
    assert result.times.size == 1


def test_sali_needs_two_dimensions():
    with pytest.raises(ValueError, match='dimension >= 2'):
        sali(lambda t, y: -y, lambda t, y: -np.eye(1), [1.0], 1.0)
