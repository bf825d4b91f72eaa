"""The step-size controller: Gustafsson's proposal, and forgetting it on a region entry."""

import numpy as np

from valve_twin.integrate import controller as ctl


def _history(h_acc=1e-5, err_acc=0.01):
    """A controller state after an accepted step of h_acc [s] with error err_acc."""
    cs = np.zeros(ctl.N_STATE)
    assert ctl.propose(err_acc, h_acc, 5, cs)[0]
    return cs


def test_gustafsson_uses_the_previous_step_until_forgotten():
    """A contact step of 1 us right after a 10 us flight step: with the flight's history
    Gustafsson's formula cuts the proposal (here by the maximum, 5x); forgotten, the
    proposal is the classical h (0.9 / err^(1/q)) the step's own error asks for."""
    err, h, order = 0.4, 1e-6, 4
    remembered = _history()
    _, h_remembered = ctl.propose(err, h, order, remembered)
    forgotten = _history()
    ctl.forget(forgotten)
    _, h_forgotten = ctl.propose(err, h, order, forgotten)
    classical = h * ctl.SAFETY / err ** (1.0 / order)
    assert abs(h_forgotten / classical - 1) < 1e-12
    assert h_remembered < 0.5 * h_forgotten
    # and the history is back after that step
    assert forgotten[ctl.C_HAVE_ACC] > 0.0


def test_a_rejection_after_forget_shrinks_by_its_error_not_by_the_first_step_rule():
    """Only the very first step (and a non-finite one) is cut by FIRST_REJECT (10x): after
    `forget` the step sizes and errors are known, so a rejection with err = 2 shrinks h by
    (2 / 0.9^q)^(1/q) only."""
    err, h, order = 2.0, 1e-6, 5
    first = np.zeros(ctl.N_STATE)
    accepted, h_first = ctl.propose(err, h, order, first)
    assert not accepted and h_first == h * ctl.FIRST_REJECT
    cs = _history()
    ctl.forget(cs)
    accepted, h_new = ctl.propose(err, h, order, cs)
    assert not accepted
    assert abs(h_new / (h * ctl.SAFETY / err ** (1.0 / order)) - 1) < 1e-12
    accepted, h_inf = ctl.propose(np.inf, h, order, cs)
    assert not accepted and h_inf == h * ctl.FIRST_REJECT
