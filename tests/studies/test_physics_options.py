"""The physics options' right-hand side (each term as documented) and the scipy reference
run of the paper's model against the compiled integrator."""

from __future__ import annotations

import numpy as np
import pytest

from valve_twin.core.model import lpm_to_si, ValveModel
from valve_twin.core.params import ValveParams
from valve_twin.studies.physics_options import (_jac, _rhs, BULK_SLOPE, CAVITATION_GAUGE_PA,
                                                flags_for, run_cell)
from valve_twin.studies.case_metrics import run_case


@pytest.fixture(scope='module')
def model():
    return ValveModel(ValveParams())


def test_each_option_changes_the_continuity_equation_as_documented(model):
    p = model.params
    y = np.array([0.5 * p.lift_max, 0.3, 2.0e6])
    q = lpm_to_si(100.0)
    base = _rhs(0.0, y, q, model.pv, flags_for(None, p))
    np.testing.assert_allclose(base, model.rhs(y, q), rtol=1e-12)
    disp = _rhs(0.0, y, q, model.pv, flags_for('displacement_flow', p))
    beta_v = p.compressibility * p.control_volume
    assert disp[2] - base[2] == pytest.approx(-p.pressure_area * y[1] / beta_v, rel=1e-9)
    bulk = _rhs(0.0, y, q, model.pv, flags_for('bulk_modulus', p))
    assert bulk[2] / base[2] == pytest.approx(1.0 + BULK_SLOPE * p.compressibility * y[2])
    low = np.array([0.0, 0.0, CAVITATION_GAUGE_PA - 1.0])
    assert _rhs(0.0, low, 0.0, model.pv, flags_for('cavitation', p))[2] >= 0.0
    assert _rhs(0.0, low, -lpm_to_si(10.0), model.pv, flags_for(None, p))[2] < 0.0
    assert np.all(base[:2] == disp[:2]) and np.all(base[:2] == bulk[:2])
    jac = _jac(0.0, y, q, model.pv, flags_for('displacement_flow', p))
    step = 1e-6
    dv = (_rhs(0.0, y + [0, step, 0], q, model.pv, flags_for('displacement_flow', p))[2] -
          disp[2]) / step
    assert jac[2, 1] == pytest.approx(dv, rel=1e-6)
    with pytest.raises(ValueError, match='option'):
        flags_for('restitution', p)


def test_the_scipy_reference_of_the_papers_model_agrees_with_the_compiled_integrator():
    row = run_cell({}, 100.0, None)
    compiled = run_case({}, 100.0)
    assert row['class'] == compiled['class'] == 'stable'
    assert row['amplitude'] < 1e-3
