"""valve_twin.analysis.bifurcation: equilibria over flow, their spectra, Hopf points."""

from __future__ import annotations

import ast
import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO
from valve_twin.analysis import (equilibrium_branch, hopf_curve, hopf_points,
                                 regime_changes)
from valve_twin.analysis.bifurcation import AnalysisError, residual_tolerance
from valve_twin.core.model import lpm_to_si, ValveModel
from valve_twin.core.params import ValveParams
from valve_twin.errors import ParameterError

FLOWS_LPM = [1.0, 2.0, 5.0, 10.0, 18.84, 20.0, 30.0, 50.0, 100.0, 200.0, 500.0]
VARIANTS = {'baseline': {}, 'heavy poppet': {'mass': 0.0205},
            'no pretension': {'pretension': 0.0}, 'pretension 30 N': {'pretension': 30.0},
            'pretension 90 N': {'pretension': 90.0},
            'low damping': {'damping': 1.0}}


def _fd_jacobian(model, y, q):
    """Central differences of f at y, steps relative to each state's scale; on a stop the
    lift step stays inside the contact's penetration (the Jacobian jumps at the stop)."""
    prm = model.params
    scale = np.array([max(abs(y[0]), 1e-6), 1e-3, max(abs(y[2]), 1e3)])
    depth = max(prm.lift_min - y[0], y[0] - prm.lift_max)
    jac = np.zeros((3, 3))
    for j in range(3):
        h = 1e-7 * scale[j]
        if j == 0 and depth > 0.0:
            h = 1e-3 * depth
        e = np.zeros(3)
        e[j] = h
        jac[:, j] = (model.rhs(y + e, q) - model.rhs(y - e, q)) / (2.0 * h)
    return jac


@pytest.fixture(scope='module')
def hopf30():
    params = ValveParams().replace(pretension=30.0)
    return params, hopf_points(params, lpm_to_si(10.0), lpm_to_si(150.0), n_flows=25)


@pytest.fixture(scope='module', params=list(VARIANTS))
def variant_branch(request):
    """(params, model, the branch over FLOWS_LPM) of one variant, computed once."""
    params = ValveParams().replace(**VARIANTS[request.param])
    return params, ValveModel(params), equilibrium_branch(params,
                                                          lpm_to_si(np.array(FLOWS_LPM)))


def test_branch_equilibria_satisfy_f_of_y_equals_zero(variant_branch):
    params, model, branch = variant_branch
    for i, q in enumerate(branch.q):
        assert branch.residual[i] <= residual_tolerance(params, branch.x[i], branch.p[i])
        y = branch.y(i)
        f = model.rhs(y, q)
        # force imbalance against the forces, flow imbalance against the flow; on a stop
        # the force is resolved to k_i times an ulp of x at best
        forces = params.pressure_area * abs(branch.p[i]) + params.pretension \
            + params.spring_stiffness * abs(y[0])
        ulp_force = params.impact_stiffness * np.spacing(abs(y[0]))
        assert abs(f[1]) * params.mass <= 1e-12 * forces + 4.0 * ulp_force
        assert abs(f[2]) * params.compressibility * params.control_volume <= 1e-9 * q
        if branch.regime[i] == 'open':
            assert branch.residual[i] < 1e-13


def test_eigenvalues_match_finite_difference_jacobian(variant_branch):
    params, model, branch = variant_branch
    for i, q in enumerate(branch.q):
        fd = np.sort_complex(np.linalg.eigvals(_fd_jacobian(model, branch.y(i), q)))
        ours = np.sort_complex(branch.eigenvalues[i])
        assert np.allclose(fd, ours, rtol=1e-5, atol=1e-6 * np.abs(ours).max()), \
            (FLOWS_LPM[i], fd, ours)


def test_leading_eigenvalue_fields():
    params = ValveParams().replace(pretension=30.0)
    branch = equilibrium_branch(params, lpm_to_si(np.array([10.0, 100.0])))
    for i in range(2):
        lam = branch.eigenvalues[i]
        lead = lam[np.argmax(lam.real)]
        assert branch.growth_rate[i] == pytest.approx(lead.real)
        assert branch.frequency_hz[i] == pytest.approx(abs(lead.imag) / (2 * np.pi))
        assert branch.damping_ratio[i] == pytest.approx(-lead.real / abs(lead))
        assert branch.pair_growth_rate[i] == pytest.approx(lead.real)
    assert branch.growth_rate[0] > 0 > branch.growth_rate[1]     # Tab. 2: 10 unstable, 100 stable
    assert list(branch.stable) == [False, True]


def test_regimes_follow_the_stops():
    base = equilibrium_branch(ValveParams(), lpm_to_si(np.array([10.0, 100.0])))
    assert list(base.regime) == ['open', 'upper']
    assert base.x[1] >= ValveParams().lift_max
    seated = equilibrium_branch(ValveParams().replace(pretension=30.0), [lpm_to_si(1.0)])
    assert seated.regime[0] == 'seat' and seated.x[0] <= 0.0
    assert np.all(base.n_equilibria == 1)


def test_baseline_and_heavy_poppet_have_no_hopf_point_and_reach_the_stop_at_25_lpm():
    for mass in (ValveParams().mass, 0.0205):
        params = ValveParams().replace(mass=mass)
        assert hopf_points(params, lpm_to_si(1.0), lpm_to_si(500.0), n_flows=41) == []
        (change,) = regime_changes(params, lpm_to_si(1.0), lpm_to_si(500.0), n_flows=41)
        assert (change.before, change.after) == ('open', 'upper')
        assert change.q_lpm == pytest.approx(25.0468, abs=1e-3)
        assert not change.changes_stability


def test_hopf_point_is_a_sign_change_of_the_leading_pair(hopf30):
    params, points = hopf30
    (h,) = points
    assert h.q_lpm == pytest.approx(53.590, abs=1e-3)
    assert 2100.0 < h.frequency_hz < 2900.0                 # the paper's pretension band
    assert abs(h.growth_rate) < 1e-9 * h.omega
    assert h.direction == 'stabilising' and h.slope < 0.0 and h.changes_stability
    below, above = equilibrium_branch(params, [h.q * (1 - 1e-6), h.q * (1 + 1e-6)]) \
        .pair_growth_rate
    assert below > 0.0 > above
    assert h.bracket[0] < h.q < h.bracket[1]


def test_lift_off_of_the_pretensioned_valve_is_a_non_smooth_loss_of_stability():
    params = ValveParams().replace(pretension=30.0)
    changes = regime_changes(params, lpm_to_si(1.0), lpm_to_si(300.0), n_flows=31)
    assert [(c.before, c.after) for c in changes] == [('seat', 'open'), ('open', 'upper')]
    lift_off = changes[0]
    assert lift_off.growth_before < 0.0 < lift_off.growth_after and lift_off.changes_stability
    assert lift_off.q_lpm == pytest.approx(3.0767, abs=1e-3)


def test_hopf_curve_over_pretension():
    curve = hopf_curve(ValveParams(), 'pretension', [30.0, 60.0, 90.0], lpm_to_si(10.0),
                       lpm_to_si(250.0), n_flows=25)
    flows = [pts[0].q_lpm for pts in curve.points]
    assert [len(p) for p in curve.points] == [1, 1, 1]
    assert flows == pytest.approx([53.590, 124.347, 189.557], abs=1e-3)
    rows = curve.rows()
    assert [r['pretension'] for r in rows] == [30.0, 60.0, 90.0]
    with pytest.raises(ValueError):
        hopf_curve(ValveParams(), 'discharge_law', [1.0], 1e-4, 1e-3)
    with pytest.raises(ParameterError):
        hopf_curve(ValveParams(), 'mass', [-1.0], 1e-4, 1e-3)


def test_a_flow_without_equilibrium_is_an_analysis_error():
    # no bleed, reverse flow: the seated valve passes none, so nothing balances it
    with pytest.raises(AnalysisError):
        equilibrium_branch(ValveParams().replace(bleed_area=0.0), [-lpm_to_si(1.0)])


def test_the_package_is_pure():
    for path in (REPO / 'valve_twin' / 'analysis').rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module] if isinstance(node, ast.ImportFrom) else [])
            for name in names:
                assert name.split('.')[0] not in ('rclpy', 'std_msgs', 'sensor_msgs'), path
    code = ('import sys, valve_twin.analysis\n'
            'sys.exit(1 if any(m.split(".")[0] == "rclpy" for m in sys.modules) else 0)\n')
    assert subprocess.run([sys.executable, '-c', code], cwd=REPO, timeout=60).returncode == 0
