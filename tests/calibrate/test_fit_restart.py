"""A fit whose residuals exceed the sensor noise is run again from its own estimate, the
better one kept, and one that stays above the threshold reported suspect."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from valve_twin.calibrate import fit as fit_module
from valve_twin.calibrate.fit import Fit, MISFIT_SUSPECT
from valve_twin.core.params import ValveParams


def _fit(sigma_p: float, damping: float) -> Fit:
    return Fit(names=('damping',), values={'damping': damping}, log_sd={'damping': 0.01},
               interval={'damping': (damping * 0.98, damping * 1.02)},
               identifiable={'damping': True}, fixed=(), nuisance={}, sigma={'p': sigma_p},
               chi2=1.0, n=1, correlation=np.eye(1), information={}, params=ValveParams(),
               prediction=(), evaluations=1)


@dataclasses.dataclass
class _Layout:
    sigma: dict


@pytest.mark.parametrize('first, second, kept, restarted, suspect', [
    (1.00, None, 1.00, False, False),          # explains the noise: no second start
    (1.40, 1.00, 1.00, True, False),           # the second start finds the minimum
    (1.40, 1.60, 1.40, True, True),            # it does not: the first kept, suspect
])
def test_a_suspect_fit_is_started_again_from_its_estimate(monkeypatch, first, second, kept,
                                                          restarted, suspect):
    starts = []
    results = iter([_fit(first, 9.5), _fit(second or 0.0, 9.0)])

    def fake_once(start, names, lay, signals, filters, progress, max_nfev):
        starts.append(start.damping)
        return next(results)

    monkeypatch.setattr(fit_module, '_fit_once', fake_once)
    out = fit_module._fit_from(ValveParams(damping=12.0), ('damping',), _Layout({'p': 1.0}),
                               None, None, lambda _: None, 10)
    assert starts == ([12.0, 9.5] if restarted else [12.0])   # again from the estimate
    assert out.misfit == {'p': kept} and out.restarted is restarted
    assert out.suspect is suspect and (kept > MISFIT_SUSPECT) is suspect
