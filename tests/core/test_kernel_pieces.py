"""The smooth pieces of the RHS: each equals the switching RHS on its own side of a stop."""

from __future__ import annotations

import numpy as np
import pytest

from valve_twin.core import kernels as kn
from valve_twin.core.model import lpm_to_si, ValveModel

MODEL = ValveModel()
PV = MODEL.pv
X1, X2 = MODEL.params.lift_min, MODEL.params.lift_max
Q = lpm_to_si(100.0)


@pytest.mark.parametrize('x, piece', [(X1 - 3e-7, kn.PIECE_SEAT), (X1, kn.PIECE_SEAT),
                                      (0.3 * X2, kn.PIECE_FREE), (X2, kn.PIECE_UPPER),
                                      (X2 + 5e-6, kn.PIECE_UPPER)])
@pytest.mark.parametrize('v, p', [(0.0, 0.0), (1.3, 8e5), (-2.0, 3e6)])
def test_each_piece_is_the_rhs_where_x_lies_in_it(x, piece, v, p):
    assert kn.piece_of(x, PV) == piece
    assert kn.derivatives_on(x, v, p, Q, PV, piece) == kn.derivatives(x, v, p, Q, PV)


@pytest.mark.parametrize('piece, x', [(kn.PIECE_SEAT, X1 + 2e-7), (kn.PIECE_FREE, X1 - 2e-7),
                                      (kn.PIECE_FREE, X2 + 2e-7), (kn.PIECE_UPPER, X2 - 2e-7)])
def test_a_piece_continues_its_own_formulas_past_the_stop(piece, x):
    """Past a stop the piece is not the switching RHS, but its smooth continuation: a
    first-order Taylor step from the stop with the piece's own Jacobian."""
    v, p = 0.7, 1.5e6
    stop = X1 if abs(x - X1) < abs(x - X2) else X2
    at_stop = np.array(kn.derivatives_on(stop, v, p, Q, PV, piece))
    past = np.array(kn.derivatives_on(x, v, p, Q, PV, piece))
    inside = stop + (stop - x)                     # the mirror point, inside the piece
    assert kn.piece_of(inside, PV) == piece or inside == stop
    slope = (at_stop - np.array(kn.derivatives_on(inside, v, p, Q, PV, piece))) / (stop - inside)
    assert past == pytest.approx(at_stop + slope * (x - stop), rel=1e-6, abs=1e-3)
    assert not np.allclose(past, kn.derivatives(x, v, p, Q, PV), rtol=1e-6)
