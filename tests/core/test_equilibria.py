"""Equilibria: the paper's cubic (with the Eq. 2A-16 typo corrected) and the full-model solver."""

from __future__ import annotations

import numpy as np
import pytest

from valve_twin.core.equilibria import (
    analytic_equilibrium, cubic_coefficients, describe_point, pressure_for_flow,
    primary_equilibrium, solve_equilibria)
from valve_twin.core.model import lpm_to_si, ValveModel
from valve_twin.core.params import ValveParams

PAPER_FLOWS = [2.0, 4.0, 8.0, 14.0, 20.0]
VARIANTS = {
    'baseline': {},
    'no pretension (case 1)': {'pretension': 0.0},
    'pretension 30 N': {'pretension': 30.0},
    'pretension 90 N': {'pretension': 90.0},
    'heavy poppet': {'mass': 0.0305},
    'literal perimeter (alpha = 1)': {'flow_area_factor': 1.0},
    'no bleed': {'bleed_area': 0.0},
    'tanh discharge law': {'discharge_law': 'tanh'},
}


@pytest.mark.parametrize('variant', VARIANTS)
@pytest.mark.parametrize('q_lpm', [2.0, 14.0, 20.0, 50.0, 100.0, 500.0, 1000.0])
def test_every_reported_equilibrium_satisfies_f_of_y_equals_zero(variant, q_lpm):
    model = ValveModel(ValveParams(**VARIANTS[variant]))
    found = solve_equilibria(model, lpm_to_si(q_lpm))
    assert found, 'no equilibrium found'
    for eq in found:
        assert eq.residual < 1e-9, (eq.x, eq.p, eq.residual)
        assert eq.p > 0.0
        assert model.params.lift_min - 1e-6 < eq.x < model.params.lift_max + 1e-6


@pytest.mark.parametrize('variant', [v for v in VARIANTS if v != 'tanh discharge law'])
@pytest.mark.parametrize('q_lpm', PAPER_FLOWS + [100.0, 500.0])
def test_paper_cubic_agrees_with_the_full_model_root(variant, q_lpm):
    model = ValveModel(ValveParams(**VARIANTS[variant]))
    q = lpm_to_si(q_lpm)
    analytic = analytic_equilibrium(model, q)
    full = primary_equilibrium(solve_equilibria(model, q))
    if analytic.case.startswith('case3'):
        # pseudo-equilibrium on a stop (Eq. 2A-18): the penalty contact penetrates by F/k_i
        penetration = model.net_force(np.array([analytic.x, 0.0, analytic.p])) \
            / model.params.impact_stiffness
        assert full.x - analytic.x == pytest.approx(penetration, rel=0.02, abs=1e-13)
        assert full.p == pytest.approx(analytic.p, rel=1e-3)
        assert full.on_stop is not None
    else:
        assert full.x == pytest.approx(analytic.x, rel=1e-9)
        assert full.p == pytest.approx(analytic.p, rel=1e-9)
        assert describe_point(model, analytic.x, analytic.p, q).residual < 1e-9


def test_reference_equilibria_of_the_calibrated_valve():
    """The closed form (Eqs. 2A-14 to 2A-18) at S = 0.226 m: 0.0591 mm / 4.98 kPa at 2 L/min,
    1.003 mm at 20."""
    model = ValveModel()
    low = analytic_equilibrium(model, lpm_to_si(2.0))
    high = analytic_equilibrium(model, lpm_to_si(20.0))
    assert low.case == 'case2' and high.case == 'case2'
    assert low.x == pytest.approx(0.0591e-3, rel=2e-3) and low.p == pytest.approx(4980, rel=2e-3)
    assert high.x == pytest.approx(1.003e-3, rel=1e-3) and high.p == pytest.approx(2440, rel=2e-3)


@pytest.mark.parametrize('q_lpm', [100.0, 500.0])
def test_pinned_pseudo_equilibrium_pressure(q_lpm):
    """Case 3: p = (rho / 2) (Q / (C_d (S x2 + A_b)))^2 at the upper stop."""
    prm = ValveParams()
    q = lpm_to_si(q_lpm)
    expected = 0.5 * prm.density * (q / (prm.cd_valve_max * (prm.perimeter * prm.lift_max
                                                             + prm.bleed_area))) ** 2
    analytic = analytic_equilibrium(ValveModel(prm), q)
    assert analytic.case == 'case3-upper' and analytic.x == prm.lift_max
    assert analytic.p == pytest.approx(expected, rel=1e-12)


def test_typo_in_eq_2a_16_would_give_a_wrong_root():
    """The printed y1^2 coefficient (2fg - ah + ef) does not solve the force balance."""
    model = ValveModel()
    prm = model.params
    q = lpm_to_si(2.0)
    k = prm.spring_stiffness
    f = prm.cd_valve_max * prm.perimeter
    e = prm.pretension / k
    printed = cubic_coefficients(model, q).copy()
    printed[1] += k * (e * f - e * f * f)         # undo the correction: e f^2 -> e f
    roots = np.roots(printed)
    z = min(r.real for r in roots if abs(r.imag) < 1e-12 and 0 < r.real < prm.stroke)
    p = 0.5 * prm.density * (q / (f * z + prm.cd_bleed_max * prm.bleed_area)) ** 2
    assert describe_point(model, z, p, q).residual > 1e-3
    correct = analytic_equilibrium(model, q)
    assert abs(z - correct.x) / correct.x > 0.1


def test_all_real_roots_are_reported_and_the_physical_one_chosen(model):
    analytic = analytic_equilibrium(model, lpm_to_si(2.0))
    assert len(analytic.real_roots) == 3
    inside = [x for x in analytic.real_roots if 0 <= x <= model.params.lift_max]
    assert inside == [analytic.x]


def test_table_2_stability_pattern_by_linearisation():
    """Paper Tab. 2 (m = 6.8768e-4 kg): pretension cells unstable exactly where published."""
    paper_unstable = {0.0: set(), 30.0: {10, 50}, 60.0: {10, 50, 100}, 90.0: {10, 50, 100}}
    for f0, unstable in paper_unstable.items():
        model = ValveModel(ValveParams(pretension=f0))
        for q_lpm in (10, 50, 100, 500):
            eq = primary_equilibrium(solve_equilibria(model, lpm_to_si(q_lpm)))
            assert eq.stable == (q_lpm not in unstable), (f0, q_lpm)
            if not eq.stable:    # a Hopf pair in the paper's 2100-2900 Hz band
                lead = eq.eigenvalues[np.argmax(eq.eigenvalues.real)]
                assert 2100 <= abs(lead.imag) / (2 * np.pi) <= 2900


def test_hopf_criterion_agrees_with_the_jacobian_eigenvalues():
    """a2 a1 < a3 a0 for the characteristic cubic of the partly-open valve (Routh-Hurwitz)."""
    for f0, q_lpm in [(30.0, 50.0), (30.0, 100.0), (90.0, 10.0), (0.35, 8.0)]:
        model = ValveModel(ValveParams(pretension=f0))
        eq = primary_equilibrium(solve_equilibria(model, lpm_to_si(q_lpm)))
        jac = model.jacobian(eq.y)
        a3, a2, a1, a0 = np.poly(jac)           # det(s I - J), leading 1
        assert (a2 * a1 < a3 * a0) == (not eq.stable), (f0, q_lpm)


def test_seated_valve_under_zero_and_negative_flow(model):
    for q_lpm in (0.0, -50.0):
        analytic = analytic_equilibrium(model, lpm_to_si(q_lpm))
        assert analytic.case == 'case3-lower'
        full = primary_equilibrium(solve_equilibria(model, lpm_to_si(q_lpm)))
        assert full.on_stop == 'seat' and full.residual < 1e-9
        assert full.p <= 0.0 and np.isfinite(full.p)


def test_tanh_law_equilibria_differ_from_constant_law():
    """With lambda_crit = 1000 (laminar to far higher flows) the 2 L/min lift rises to about
    0.31 mm."""
    tanh = ValveModel(ValveParams(discharge_law='tanh'))
    eq = primary_equilibrium(solve_equilibria(tanh, lpm_to_si(2.0)))
    assert eq.x == pytest.approx(0.308e-3, rel=0.02)
    assert eq.residual < 1e-9


def test_pressure_for_flow_inverts_the_orifice_laws():
    for law in ('constant', 'tanh'):
        model = ValveModel(ValveParams(discharge_law=law))
        x = np.linspace(-1e-6, ValveParams.lift_max, 50)
        for q in (lpm_to_si(7.0), -lpm_to_si(30.0), 1e-9):
            p = pressure_for_flow(model, x, q)
            q_v, q_b = model.flows(np.stack([x, np.zeros_like(x), p]))
            np.testing.assert_allclose(q_v + q_b, q, rtol=1e-12)
    closed = ValveModel(ValveParams(bleed_area=0.0))
    assert np.isnan(pressure_for_flow(closed, np.array([-1e-7]), 1e-4)).all()


def test_the_pressure_for_a_flow_is_within_a_few_ulps_of_the_root():
    """The flow balance changes sign within 16 ulps of p, for lifts from closed to full."""
    for law in ('constant', 'tanh'):
        model = ValveModel(ValveParams(discharge_law=law))
        x = np.concatenate([[-1e-6, 0.0], np.geomspace(1e-9, ValveParams.lift_max, 40)])
        for q in (lpm_to_si(500.0), lpm_to_si(7.0), -lpm_to_si(30.0), 1e-9):
            p = pressure_for_flow(model, x, q)
            band = 16.0 * np.spacing(np.abs(p))
            for side, expected in ((-1.0, -1.0), (1.0, 1.0)):
                p_side = p + side * np.sign(q) * band
                q_v, q_b = model.flows(np.stack([x, np.zeros_like(x), p_side]))
                np.testing.assert_array_equal(np.sign(np.sign(q) * (q_v + q_b - q)), expected)
