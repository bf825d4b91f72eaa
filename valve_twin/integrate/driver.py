"""The integration loop: steps, step-size control, stop-crossing location, dense sampling.

Pure module (numpy + numba's register_jitable); generic over the system, which is passed
as five functions (register_jitable, so that compiled callers can be cached)::

    rhs(t, y, args, out)        f(t, y)
    jac(t, y, args, out)        df/dy
    dfdt(t, y, args, out)       df/dt (explicit time dependence, e.g. a flow profile)
    region(y, args) -> int      which smooth piece of a piecewise RHS y lies in
    gap(y, args, r) -> float    how far y lies inside piece r: >= 0 there (> 0 inside an
                                open piece), negative beyond; continuous in y (a
                                distance to the switch), or +1 / -1 (then the switches
                                are located by bisection)

and the stepper, `rodas4.rodas4_step` or a system's own with the same signature
(`valve_stepper.valve_step`, which takes DOPRI5, exprb43 or RODAS4 steps). A stepper
returns (error norm, order of the method it used, evaluations of f, LU factorisations,
the step size it took: the one asked for or shorter, the fraction of the step from which
on it may be cut on its dense output: `dense.CUT_ANYWHERE`, `CUT_NEVER` or between) and
writes the step's dense output in the power form of
`dense.py`; the controller takes the order from it. A stepper integrates the smooth
piece its start state lies in: the valve's stepper continues that piece's formulas past
the stop (`kernels.derivatives_on`), so that no stage of a step that strays across a
stop sees a kink; a stepper whose RHS switches inside the step works too, less cheaply.

Switch location: after a step that passes the error test, the region is checked at the
step's end and at interior points of its dense output; if it changed, the crossing is
located on the dense output (`_locate`: the ITP method on the system's gap, a
continuous distance into the region), and the step ends just past it, so no accepted
step straddles a switch of the piecewise force. A step whose dense output is as
accurate as its end is cut there, by restricting its dense output (a polynomial) to the
part before the switch; the stepper says so per step (DOPRI5's quartic always, exprb43's
sextic where it also holds the velocity to the velocity's own scale). Any other step is
redone to end just past it: RODAS4's dense output has order 3 against its step's 4, and
exprb43's velocity, where its sextic holds it only in the contact's energy norm, would
let a velocity error through that lift-off turns into a lift error (measured with the
quartic it had before: cutting moved the settling cells to 4e-5 to 3e-3 of the stroke
from the reference). Where the redo lands just short of the switch, or a step leaves
its piece at its very start, the step is cut at the switch the same way (or continued
by at most 1 % past its end), so every step starts in the piece it integrates. The
step sequence never depends on where `advance` is asked to stop (steps may overshoot
t_target; the samples beyond it are emitted by the next call), so chunked and one-shot
runs are identical.

A rejected step whose dense output crosses a switch is retried with the step that
reaches the switch (one retry instead of a cascade of step-size cuts). The first step in
a region starts from what the last entry by the same transition learned (h_mem[r0, r1]:
the step the controller proposed after that entry's first whole step, grown by at most
ENTRY_GROWTH from that step), else from the largest step of the previous visit of the
region (h_mem[r1, r1]), since the pieces differ in time scale by orders of magnitude (free
flight against the stiff contact), and an up-flight off the seat is not a down-flight off
the upper stop. The controller forgets its step history there (`controller.forget`).

Session state (all arrays, owned by the caller and updated in place): fs[F_*] floats,
ist[I_*] counters, cs controller state, y / y_old / dense of the last step, h_mem (step
sizes remembered per transition between regions, and per region on its diagonal).
The loop borrows every array it is given (`borrow.py`: views that numba does not
reference-count), so the system's functions and the stepper must not keep an array they
are passed beyond their call (none does: they read and write them in place).
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

from valve_twin.integrate import controller, rodas4
from valve_twin.integrate.borrow import borrowed
from valve_twin.integrate.dense import N_ROWS, dense_eval, dense_restrict

(F_T, F_T_OLD, F_H, F_T0, F_DT, F_RTOL, F_H_MAX, F_EVENT_RETRY, F_H_CUT, F_VISIT_MAX,
 F_RECOVERED_AT, F_ENTERED_FROM) = range(12)
N_F = 12
# I_NJEV counts every attempt; I_EVENTS the steps redone to end at a located switch (a
# step cut there on its dense output is not redone, and not counted)
I_EMITTED, I_STEPS, I_REJECTED, I_NFEV, I_NJEV, I_NLU, I_EVENTS, I_STATUS, I_RECOVERIES = range(9)
N_I = 9

N_PROBES = 4                             # a step's dense output is checked for a switch
                                         # at theta = 1/4, 2/4, 3/4, 1
THETA_TOL = 2.0 ** -48                   # width of the crossing bracket, in steps, at least
TIME_ULPS = 4.0                          # and in units in the last place of the time
ITP_KAPPA1 = 0.2                         # ITP's truncation (order 2), per first bracket
ITP_SLACK = 1                            # ITP's iterations beyond bisection's, at most
THETA_MIN = 1e-3                         # a switch this close to a step's start counts as at it
PREDICT_MAX = 0.9                        # a predicted switch must cut a failed step by 10 %
CONTINUE_MAX = 1e-2                      # a redo that lands short of its switch is continued
                                         # across it on its dense output, by <= 1 % of it
NONFINITE_RETRIES = 30
H_INITIAL_MAX = 1e-6                     # [s] cap of the automatic first step
ENTRY_GROWTH = 1.25                      # an entry's remembered first step grows by <= 25 %
                                         # from one entry to the next

S_SUCCESS, S_MAX_STEPS, S_STEP_TOO_SMALL, S_NONFINITE, S_OUTPUT_FULL = range(5)


@register_jitable(inline='always')
def _copy(src, dst):
    """dst[:] = src for 1-D arrays, as a plain loop (slice assignment costs ~25 ns here)."""
    for i in range(src.size):
        dst[i] = src[i]


@register_jitable
def _locate(region, gap, args, r0, y, dense1, lo, hi, tol, tmp):
    """The switch on the last attempt's dense output, bracketed by theta in [lo, hi]
    (region r0 at lo, not at hi): returns the upper end of the bracket once it is at most
    tol wide (`_theta_tol`).

    The ITP method (interpolate, truncate, project: Oliveira & Takahashi, ACM TOMS 47,
    2021) on the system's gap, which is superlinear where the gap crosses zero
    transversally and never takes more than ITP_SLACK iterations beyond bisection's
    count: where it grazes zero (a contact touched at low speed), or for a gap that only
    says inside (+1) or outside (-1). A point is kept a margin inside the bracket, at
    least tol / 2: that closes the bracket across a root found to within it. The margin
    doubles while the points it places stay on one side (regula falsi creeping towards
    a grazed root). A call, not written out in the loop: it runs once per switch only.
    """
    dense_eval(y, dense1, lo, tmp)
    g_lo = max(gap(tmp, args, r0), 0.0)         # >= 0 inside r0, <= 0 beyond
    dense_eval(y, dense1, hi, tmp)
    g_hi = min(gap(tmp, args, r0), 0.0)
    eps = 0.5 * tol
    reach = eps                         # eps 2^(n_max - j): bisection's count plus ITP_SLACK
    while reach < 0.5 * (hi - lo):
        reach *= 2.0
    reach *= 2.0 ** ITP_SLACK
    kappa1 = ITP_KAPPA1 / (hi - lo)
    margin_lo = eps
    margin_hi = eps
    while hi - lo > tol and reach >= eps:
        mid = 0.5 * (lo + hi)
        radius = reach - 0.5 * (hi - lo)
        delta = kappa1 * (hi - lo) * (hi - lo)
        falsi = (g_lo * hi - g_hi * lo) / (g_lo - g_hi) if g_lo > g_hi else mid
        sigma = 1.0 if mid >= falsi else -1.0
        theta = falsi + sigma * delta if delta <= abs(mid - falsi) else mid
        if abs(theta - mid) > radius:
            theta = mid - sigma * radius
        at_lo = theta < lo + margin_lo
        at_hi = theta > hi - margin_hi
        theta = min(max(theta, lo + min(margin_lo, 0.5 * (hi - lo))),
                    hi - min(margin_hi, 0.5 * (hi - lo)))
        dense_eval(y, dense1, theta, tmp)
        g = gap(tmp, args, r0)
        if region(tmp, args) != r0:
            hi = theta
            g_hi = min(g, 0.0)
            margin_hi = 2.0 * margin_hi if at_hi else eps
            margin_lo = eps
        else:
            lo = theta
            g_lo = max(g, 0.0)
            margin_lo = 2.0 * margin_lo if at_lo else eps
            margin_hi = eps
        reach *= 0.5
    return hi


@register_jitable(inline='always')
def _theta_tol(t, h):
    """Width of the bracket a switch is located to, as a fraction of the step [t, t + h]:
    THETA_TOL, or where coarser, TIME_ULPS units in the last place of t (the switch's
    time is not representable more finely)."""
    return max(THETA_TOL, TIME_ULPS * np.finfo(np.float64).eps * (abs(t) + abs(h)) / h)


@register_jitable
def _initial_step(rhs, args, t, y, rtol, atol, h_max, f):
    rhs(t, y, args, f)
    d0 = 0.0
    d1 = 0.0
    for i in range(y.size):
        sk = atol[i] + rtol * abs(y[i])
        d0 += (y[i] / sk) ** 2
        d1 += (f[i] / sk) ** 2
    d0 = np.sqrt(d0 / y.size)
    d1 = np.sqrt(d1 / y.size)
    h = 0.01 * d0 / d1 if (d0 > 1e-5 and d1 > 1e-5) else 1e-9
    return min(h, H_INITIAL_MAX, h_max)


@register_jitable
def advance_loop(rhs, jac, dfdt, region, gap, step, args, fs, ist, cs, y, y_old, dense, atol,
                 h_mem, first_entry, t_target, out_t, out_y, max_steps):
    """Integrate until t >= t_target, emitting grid samples; returns the number written.

    first_entry[r] is set to the end time of the first accepted step that enters region r
    (just past the located switch), if it is still negative. Allocates the loop's work
    arrays, which the loop borrows with all the others (`_loop`).
    """
    n = y.size
    return _loop(rhs, jac, dfdt, region, gap, step, args, fs, ist, cs, y, y_old, dense,
                 atol, h_mem, first_entry, t_target, out_t, out_y, max_steps,
                 np.empty(cs.size), rodas4.workspace(n), np.empty(n), np.empty((N_ROWS, n)),
                 np.empty(n))


@register_jitable
def _loop(rhs, jac, dfdt, region, gap, step, args, fs, ist, cs, y, y_old, dense, atol,
          h_mem, first_entry, t_target, out_t, out_y, max_steps, cs_saved, ws, y1, dense1,
          tmp):
    """`advance_loop` with its work arrays: the step's controller state before it, the
    generic stepper's workspace, the step's end, its dense output and a state.

    Every array argument is borrowed (`borrow.py`) before the loop, so that the calls it
    makes per attempt (the stepper, and the stepper's to the right-hand side) pass them
    without reference counting: arguments outlive the call.
    """
    (args, fs, ist, cs, y, y_old, dense, atol, h_mem, first_entry, out_t, out_y, cs_saved,
     ws, y1, dense1, tmp) = borrowed((args, fs, ist, cs, y, y_old, dense, atol, h_mem,
                                      first_entry, out_t, out_y, cs_saved, ws, y1, dense1,
                                      tmp))
    n = y.size
    rtol = fs[F_RTOL]
    ist[I_STATUS] = S_SUCCESS
    if fs[F_H] <= 0.0:
        fs[F_H] = _initial_step(rhs, args, fs[F_T], y, rtol, atol, fs[F_H_MAX], tmp)
        ist[I_NFEV] += 1
    t0, dt = fs[F_T0], fs[F_DT]
    slack = 1e-9 * dt
    n_out = 0
    attempts = 0
    bad = 0
    r0 = region(y, args)                         # the region of y (y changes on acceptance)
    while True:
        # Emit the grid samples inside the last accepted step and <= t_target. (The two
        # blocks of this loop that run after every attempt, this one and the probes of the
        # switch search below, are written out: as calls they cost 17 % of an attempt, and
        # numba's inliner mis-scopes their loops.)
        t, t_old = fs[F_T], fs[F_T_OLD]
        tk = t0 + ist[I_EMITTED] * dt
        while tk <= t_target + slack and tk <= t + slack:
            if n_out >= out_t.size:
                ist[I_STATUS] = S_OUTPUT_FULL
                break
            if t == t_old:
                _copy(y, tmp)
            else:
                dense_eval(y_old, dense, (tk - t_old) / (t - t_old), tmp)
            out_t[n_out] = tk
            for i in range(n):
                out_y[n_out, i] = tmp[i]
            n_out += 1
            ist[I_EMITTED] += 1
            tk = t0 + ist[I_EMITTED] * dt
        if not (fs[F_T] < t_target and ist[I_STATUS] == S_SUCCESS):
            break
        if attempts >= max_steps:
            ist[I_STATUS] = S_MAX_STEPS
            break
        attempts += 1
        t = fs[F_T]
        h = min(fs[F_H], fs[F_H_MAX])
        if h <= 16.0 * np.finfo(np.float64).eps * max(abs(t), 1e-6):
            # A grazing contact can drive the switch handling into ever shorter steps.
            # Recover once per time point: drop the switch bookkeeping and restart from
            # the region's step size; fail only if that collapses too.
            if fs[F_RECOVERED_AT] == t:
                ist[I_STATUS] = S_STEP_TOO_SMALL
                break
            fs[F_RECOVERED_AT] = t
            fs[F_EVENT_RETRY] = 0.0
            fs[F_H_CUT] = 0.0
            fs[F_H] = max(h_mem[r0, r0], 1e3 * h)
            ist[I_RECOVERIES] += 1
            continue
        err, order, n_fev, n_lu, h, cut_from = step(rhs, jac, dfdt, args, t, y, h, rtol,
                                                    atol, y1, dense1, ws)
        ist[I_NFEV] += n_fev
        ist[I_NJEV] += 1
        ist[I_NLU] += n_lu
        bad = bad + 1 if err == np.inf else 0
        if bad > NONFINITE_RETRIES:
            ist[I_STATUS] = S_NONFINITE
            break
        _copy(cs, cs_saved)
        accept, h_new = controller.propose(err, h, order, cs)
        event_retry = fs[F_EVENT_RETRY] > 0.0
        fs[F_EVENT_RETRY] = 0.0
        h_was_cut = fs[F_H_CUT] > 0.0
        fs[F_H_CUT] = 0.0
        # theta: the fraction of the step at which the region first differs from r0 on
        # the dense output (-1: none), to locate a switch after an accepted step and to
        # predict one after a rejected (finite) step that was not itself a retry.
        theta = -1.0
        if (not event_retry) if accept else (err < np.inf and not (event_retry or h_was_cut)):
            lo = 0.0
            k = 1
            while k <= N_PROBES and theta < 0.0:
                dense_eval(y, dense1, k / N_PROBES, tmp)
                if region(tmp, args) != r0:
                    theta = k / N_PROBES
                else:
                    lo = k / N_PROBES
                k += 1
            if theta > 0.0:
                theta = _locate(region, gap, args, r0, y, dense1, lo, theta, _theta_tol(t, h),
                                tmp)
        if not accept:
            ist[I_REJECTED] += 1
            fs[F_H] = h_new
            if THETA_MIN < theta < PREDICT_MAX:        # predict the switch
                fs[F_H] = theta * h
                fs[F_H_CUT] = 1.0
            continue
        if THETA_MIN < theta < cut_from:
            fs[F_H] = theta * h                  # redo the step to end just past the switch
            _copy(cs_saved, cs)
            ist[I_EVENTS] += 1
            fs[F_EVENT_RETRY] = 1.0
            fs[F_H_CUT] = 1.0
            continue
        # The part of this step that is kept, as a fraction of it: all of it, or, where
        # the step left its piece at the very start, up to the switch; where a redo
        # landed just short of the switch, its dense output continued across it.
        keep = 1.0
        if theta > 0.0:
            keep = theta
        elif event_retry and region(y1, args) == r0:
            lo = 1.0
            hi = -1.0
            reach = 1e-6
            while reach <= CONTINUE_MAX and hi < 0.0:
                dense_eval(y, dense1, 1.0 + reach, tmp)
                if region(tmp, args) != r0:
                    hi = 1.0 + reach
                else:
                    lo = 1.0 + reach
                reach *= 10.0
            if hi > 0.0:
                keep = _locate(region, gap, args, r0, y, dense1, lo, hi, _theta_tol(t, h), tmp)
        if keep != 1.0:
            dense_eval(y, dense1, keep, tmp)   # the state the search found
            dense_restrict(y, y1, dense1, keep)
            _copy(tmp, y1)
            h = keep * h
        r1 = region(y1, args)
        if r1 == r0:
            if not (keep != 1.0 or h_was_cut):
                fs[F_VISIT_MAX] = max(fs[F_VISIT_MAX], h)
                if fs[F_ENTERED_FROM] > 0.0:     # the first whole step of this visit
                    h_mem[int(fs[F_ENTERED_FROM]) - 1, r0] = min(h_new, ENTRY_GROWTH * h)
            fs[F_ENTERED_FROM] = 0.0
        else:
            if fs[F_VISIT_MAX] > 0.0:
                h_mem[r0, r0] = fs[F_VISIT_MAX]
            fs[F_VISIT_MAX] = 0.0
            if h_mem[r0, r1] > 0.0:              # how the last such entry went on
                h_new = h_mem[r0, r1]
            elif h_mem[r1, r1] > 0.0:            # the time scale of the piece just entered
                h_new = h_mem[r1, r1]
            fs[F_ENTERED_FROM] = r0 + 1.0
            controller.forget(cs)
        if r1 != r0 and first_entry[r1] < 0.0:
            first_entry[r1] = t + h
        fs[F_T_OLD] = t
        fs[F_T] = t + h
        _copy(y, y_old)
        _copy(y1, y)
        for row in range(N_ROWS):               # element-wise: a row view costs a refcount
            for i in range(n):
                dense[row, i] = dense1[row, i]
        ist[I_STEPS] += 1
        fs[F_H] = h_new
        r0 = r1
    return n_out
