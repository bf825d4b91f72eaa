"""Step-size control: accept or reject a step from its error norm and propose the next h.

Pure module (numba's register_jitable). The predictive (Gustafsson) controller of Hairer &
Wanner, Solving ODEs II, Sec. IV.8, Eq. (8.21): after an accepted step the proposal is
the smaller of the classical one, h err^(-1/q), and one that also uses the previous
accepted step, which damps the oscillating step sequences a non-smooth RHS provokes.
The controller state is a small float array passed in and out (nothing hidden).
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

SAFETY = 0.9           # aim at err = 0.9^q instead of 1
MAX_SHRINK = 5.0       # h_new >= h / 5
MAX_GROWTH = 6.0       # h_new <= 6 h
FIRST_REJECT = 0.1     # shrink factor when the first step or a non-finite step is rejected
ERR_FLOOR = 1e-2       # floor of the remembered error (Gustafsson's formula divides by it)

# controller state layout (C_HAVE_ACC: 1 after an accepted step, 0 before any, -1 after `forget`)
C_H_ACC, C_ERR_ACC, C_HAVE_ACC, C_LAST_REJECTED = range(4)
N_STATE = 4


@register_jitable
def _root(value, order):
    """value ** (1 / order), with two square roots for order 4 (pow costs ~10x more)."""
    if order == 4:
        return np.sqrt(np.sqrt(value))
    return value ** (1.0 / order)


@register_jitable(inline='always')
def propose(err, h, order, cs):
    """Return (accept, h_new) for a step of size h with error norm err; updates cs."""
    fac = max(1.0 / MAX_GROWTH, min(MAX_SHRINK, _root(err, order) / SAFETY))
    if err <= 1.0:
        h_new = h / fac
        if cs[C_HAVE_ACC] > 0.0:
            fac_gus = (cs[C_H_ACC] / h) * _root(err * err / cs[C_ERR_ACC], order) / SAFETY
            fac_gus = max(1.0 / MAX_GROWTH, min(MAX_SHRINK, fac_gus))
            h_new = h / max(fac, fac_gus)
        if cs[C_LAST_REJECTED] > 0.0:
            h_new = min(h_new, h)
        cs[C_H_ACC] = h
        cs[C_ERR_ACC] = max(ERR_FLOOR, err)
        cs[C_HAVE_ACC] = 1.0
        cs[C_LAST_REJECTED] = 0.0
        return True, h_new
    if cs[C_HAVE_ACC] == 0.0 or err == float('inf'):     # (-1 after `forget`: by err)
        h_new = h * FIRST_REJECT
    else:
        h_new = h / fac
    cs[C_LAST_REJECTED] = 1.0
    return False, h_new


@register_jitable(inline='always')
def forget(cs):
    """Drop the step history, for a step that enters another smooth piece of a piecewise
    RHS, whose time scale the previous steps do not tell (Gustafsson's formula would
    compare a flight's step with a contact's): the next proposal is the classical one. A
    rejection still shrinks h by its error, not by FIRST_REJECT: its error is known."""
    cs[C_HAVE_ACC] = -1.0
    cs[C_LAST_REJECTED] = 0.0
