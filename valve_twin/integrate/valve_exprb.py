"""An exponential Rosenbrock step of the valve on a stop, exact for its contact mode.

Pure module (numpy + numba's register_jitable). On a stop the valve is nearly linear: the
penalty spring makes the poppet a lightly damped 0.15-0.6 MHz oscillator, coupled to the
pressure, and what is nonlinear (the orifice's square root, the opening's area) changes
smoothly within a contact. A Rosenbrock or Runge-Kutta step has to resolve the
oscillator's phase, at omega h ~ 0.1-0.3 where the rebound's velocity is kept to rtol
(~29 RODAS4 attempts per upper-stop contact of the sustained full-stroke chatter). An
exponential Rosenbrock step integrates the linearisation at its start exactly, whatever
omega h, and leaves only the nonlinear remainder to the error control.

Method: exprb43 of Hochbruck, Ostermann & Schweitzer (SIAM J. Numer. Anal. 47, 2009;
Hochbruck & Ostermann, Acta Numerica 2010), order 4 with an embedded order-3 solution.
With J = df/dy and f_t = df/dt at (t0, y0), and the remainder of the linearisation
N(t, y) = f(t, y) - f0 - J (y - y0) - (t - t0) f_t::

    U2 = y0 + h/2 phi1(hJ/2) f0 + (h/2)^2 phi2(hJ/2) f_t,          D2 = N(t0 + h/2, U2)
    U3 = y0 + h phi1(hJ) (f0 + D2) + h^2 phi2(hJ) f_t,              D3 = N(t0 + h, U3)
    y1 = y0 + h phi1 f0 + h^2 phi2 f_t + h (16 phi3 - 48 phi4) D2 + h (-2 phi3 + 12 phi4) D3
    error estimate: y1 minus the order-3 solution (the phi4 terms) = 12 h phi4(hJ)(D3 - 4 D2)

with phi_k(z) = sum_j z^j / (j + k)!. The weights are variation of constants with N
interpolated as alpha tau^2 + beta tau^3 through D2 and D3, which also gives the
continuous solution: y(tau) = y0 + tau phi1(tau J) f0 + tau^2 phi2(tau J) f_t +
2 tau^3 phi3(tau J) alpha + 6 tau^4 phi4(tau J) beta, alpha = (8 D2 - D3) / h^2,
beta = 2 (D3 - 4 D2) / h^3 (the order-3 solution is beta = 0).

The phi functions act through J's eigen-decomposition, in closed form for the valve's
J = [[0, 1, 0], [j10, j11, j12], [j20, 0, j22]]: one real eigenvalue r (the pressure's
relaxation; Newton's method on the characteristic cubic) and the contact oscillator's
complex pair lam, conj(lam) (the deflated quadratic), with eigenvectors
e = (1, lam, j20 / (lam - j22)) and e_r = (-j12, -j12 r, j10 + j11 r - r^2) / (its last
entry). A real vector is 2 Re(c e) + c_r e_r, with (Re c, Im c, c_r) from one real 3x3
solve. The phi functions of each mode at theta h lam, theta = k/8, come from one
exponential and one evaluation at theta = 1/8, by the addition formula of
`phi1234_of_sum` (cheaper than an evaluation at each theta). Where J has no complex pair
(an overdamped contact: only for a soft impact_stiffness) or the eigenvectors are
nearly dependent, the step says so (-1) and the caller takes another method.

Dense output: the sextic (power form of `dense.py`) through the continuous solution at
theta = 0, 1/8, 1/4, 1/2, 3/4, 7/8, 1 (the driver probes for a switch at the quarters).
How far it strays from that solution at theta = 3/8 and 5/8, where the sextic's node
polynomial is within 10 % of its largest, is part of the error: in the lift and the
pressure, and in the velocity as the lift error it makes in the contact mode. A step
whose sextic also holds the velocity to the velocity's own scale there says it may be
cut on its dense output from theta = CUT_FROM on (the driver then cuts it at a stop
crossing there instead of redoing it). Earlier in the step the continuous solution,
which interpolates the remainder over the whole step, is less accurate than a step to
there: at micro-bounce lift-offs cut at theta < 1/4 the velocity differed from the
redo's by up to 1.6 of its scale, and the heavy poppets' cells at 50-100 L/min moved to
1.5-3e-5 of the stroke from the reference. On the seat, where the lift's scale is its
absolute tolerance, the fit limits the step: a quartic through the quarters holds it to
omega h ~ 0.75, six attempts per seat contact of the full-stroke chatter; the sextic to
omega h ~ 2, two. Cutting with the quartic kept a 2 nm micro-bounce alive at the upper
stop of T1_m0.0105_Q100 (3 900 -> 86 000 steps); the sextic does not. A step is also
never asked for beyond OMEGA_H_MAX of the oscillator.
"""

from __future__ import annotations

import math

import numpy as np
from numba.extending import register_jitable

from valve_twin.core import kernels as kn
from valve_twin.core.flow_input import flow_slope
from valve_twin.integrate.dense import CUT_NEVER
from valve_twin.integrate.valve_rodas4 import finish_step, rhs_at

ORDER = 4               # the embedded solution has order 3: the estimate is O(h^4)
N_FEV_PER_STEP = 3      # f at the start (the caller's), at U2 and at U3
OMEGA_H_MAX = 3.0       # cap of |lam| h, about half a period of the contact oscillator
SERIES_RADIUS = 1.0     # |z| below which phi_k(z) is summed from its series
SERIES_TERMS = 17       # terms of the series of phi4 (|z|^17 / 21! < 2e-20 at |z| = 1)
PHI4_SERIES = 1.0 / np.array([math.factorial(j + 4) for j in range(SERIES_TERMS)], dtype=float)
NEWTON_STEPS = 30       # for the real eigenvalue
NEWTON_RTOL = 1e-14
DEPENDENCE = 1e-10      # |det| / (scale of its terms) of the eigenvectors below which
                        # they count as dependent
NO_MODES = -1.0         # the error norm returned where the step does not apply
CUT_FROM = 0.25         # a step whose sextic holds every component may be cut from here on

# the sextic through theta = FIT_NODES: its power coefficients are SEXTIC @ d, d the
# increments at those theta
FIT_NODES = (0.125, 0.25, 0.5, 0.75, 0.875, 1.0)
SEXTIC = np.linalg.inv(np.array([[theta ** j for j in range(1, 7)] for theta in FIT_NODES]))
FIT_CHECKS = (0.375, 0.625)   # theta where the sextic is compared with the solution


@register_jitable
def phi1234(z):
    """(phi1(z), phi2(z), phi3(z), phi4(z)) for a real or complex z."""
    return phi1234_given_exp(z, np.exp(z))


@register_jitable
def phi1234_given_exp(z, exp_z):
    """`phi1234` with exp(z) supplied: the series of phi4 inside SERIES_RADIUS, else
    phi_k = (phi_{k-1} - 1/(k-1)!) / z from exp(z). A call, not inlined (numba's inliner
    mis-scopes its loop)."""
    if abs(z) < SERIES_RADIUS:
        s = z * 0.0 + PHI4_SERIES[SERIES_TERMS - 1]
        for j in range(SERIES_TERMS - 2, -1, -1):   # Horner: sum_j z^j / (j + 4)!
            s = s * z + PHI4_SERIES[j]
        p3 = 1.0 / 6.0 + z * s
        p2 = 0.5 + z * p3
        return 1.0 + z * p2, p2, p3, s
    inv_z = 1.0 / z
    p1 = (exp_z - 1.0) * inv_z
    p2 = (p1 - 1.0) * inv_z
    p3 = (p2 - 0.5) * inv_z
    return p1, p2, p3, (p3 - 1.0 / 6.0) * inv_z


@register_jitable(inline='always')
def phi1234_of_sum(phi_a, a, phi_b, b, exp_bz):
    """phi1..phi4 at (a + b) z from those at a z and b z and exp(b z) (a, b > 0): with
    tau^k phi_k(tau z) = int_0^tau exp((tau - s) z) s^(k-1) / (k-1)! ds split at s = a,
    (a+b)^k phi_k((a+b) z) = exp(b z) a^k phi_k(a z)
                             + sum_{j<k} a^(k-1-j) / (k-1-j)! b^(j+1) phi_{j+1}(b z)."""
    a1, a2, a3, a4 = phi_a
    b1, b2, b3, b4 = phi_b
    u1, u2, u3, u4 = b * b1, b * b * b2, b * b * b * b3, b * b * b * b * b4   # b^k phi_k(bz)
    s = 1.0 / (a + b)
    p1 = (exp_bz * a * a1 + u1) * s
    p2 = (exp_bz * a * a * a2 + a * u1 + u2) * s * s
    p3 = (exp_bz * a * a * a * a3 + 0.5 * a * a * u1 + a * u2 + u3) * s * s * s
    p4 = (exp_bz * a * a * a * a * a4 + a * a * a / 6.0 * u1 + 0.5 * a * a * u2 + a * u3
          + u4) * s * s * s * s
    return p1, p2, p3, p4


@register_jitable(inline='always')
def phi1234_at_eighths(z):
    """phi1..phi4 at theta z for theta = 1/8, 1/4, 3/8, 1/2, 5/8, 3/4, 7/8, 1 (a tuple of
    eight), from one exponential and one phi evaluation at z/8 (`phi1234_of_sum`)."""
    e8 = np.exp(0.125 * z)
    p8 = phi1234_given_exp(0.125 * z, e8)
    e4 = e8 * e8
    p4 = phi1234_of_sum(p8, 0.125, p8, 0.125, e8)
    p38 = phi1234_of_sum(p4, 0.25, p8, 0.125, e8)
    p2 = phi1234_of_sum(p4, 0.25, p4, 0.25, e4)
    p58 = phi1234_of_sum(p2, 0.5, p8, 0.125, e8)
    p34 = phi1234_of_sum(p2, 0.5, p4, 0.25, e4)
    p78 = phi1234_of_sum(p34, 0.75, p8, 0.125, e8)
    p1 = phi1234_of_sum(p2, 0.5, p2, 0.5, e4 * e4)
    return p8, p4, p38, p2, p58, p34, p78, p1


@register_jitable
def contact_modes(j10, j11, j12, j20, j22):
    """(r, lam, ok): the valve Jacobian's real eigenvalue r and the eigenvalue lam of
    its complex pair with Im lam > 0 [1/s]; ok is False where J has three real
    eigenvalues or Newton's method does not converge."""
    a2 = -(j11 + j22)                     # det(lam I - J) = lam^3 + a2 lam^2 + a1 lam + a0
    a1 = j11 * j22 - j10
    a0 = j10 * j22 - j12 * j20
    if not (a1 > 0.0 and np.isfinite(a0) and np.isfinite(a2)):
        return 0.0, 0j, False
    r = -a0 / a1                          # the root where a1 dominates (the stiff spring)
    converged = False
    for _ in range(NEWTON_STEPS):
        slope = (3.0 * r + 2.0 * a2) * r + a1
        if slope == 0.0:
            break
        d = (((r + a2) * r + a1) * r + a0) / slope
        r -= d
        if abs(d) <= NEWTON_RTOL * abs(r):
            converged = True
            break
    b = a2 + r                            # the pair: lam^2 + b lam + c = 0
    c = a1 + r * b
    disc = 4.0 * c - b * b
    if not (converged and disc > 0.0):
        return r, 0j, False
    return r, complex(-0.5 * b, 0.5 * np.sqrt(disc)), True


@register_jitable
def _in_modes(basis, w0, w1, w2):
    """(c, c_r) with w = 2 Re(c e) + c_r e_r (Cramer's rule on the basis of `valve_exprb_on`)."""
    m00, m01, m02, m10, m11, m12, m20, m21, m22, inv_det = basis
    s0 = (w0 * (m11 * m22 - m12 * m21) - m01 * (w1 * m22 - m12 * w2)
          + m02 * (w1 * m21 - m11 * w2)) * inv_det
    s1 = (m00 * (w1 * m22 - m12 * w2) - w0 * (m10 * m22 - m12 * m20)
          + m02 * (m10 * w2 - w1 * m20)) * inv_det
    s2 = (m00 * (m11 * w2 - w1 * m21) - m01 * (m10 * w2 - w1 * m20)
          + w0 * (m10 * m21 - m11 * m20)) * inv_det
    return complex(s0, s1), s2


@register_jitable
def _from_modes(vectors, s, sr):
    """The state increment 2 Re(s e) + sr e_r, e = (1, lam, e2), e_r = (er0, er1, 1)."""
    lam, e2, er0, er1 = vectors
    return 2.0 * s.real + er0 * sr, 2.0 * (lam * s).real + er1 * sr, 2.0 * (e2 * s).real + sr


@register_jitable
def _mode_share(phis, tau, a, b, alpha, beta):
    """tau phi1 a + tau^2 phi2 b + 2 tau^3 phi3 alpha + 6 tau^4 phi4 beta, with the
    phi_k at tau times the mode's eigenvalue: a mode's share of y(t0 + tau) - y0."""
    p1, p2, p3, p4 = phis
    return tau * (p1 * a + tau * (p2 * b + tau * (2.0 * p3 * alpha + 6.0 * tau * p4 * beta)))


@register_jitable
def _increment(vectors, tau, phis, coefs, phis_r, coefs_r):
    """y(t0 + tau) - y0 from both modes: their phi functions at tau lam and tau r, and
    their coefficients (a, b, alpha, beta) of f0, f_t and the remainder (`_mode_share`)."""
    a, b, alpha, beta = coefs
    a_r, b_r, alpha_r, beta_r = coefs_r
    return _from_modes(vectors, _mode_share(phis, tau, a, b, alpha, beta),
                       _mode_share(phis_r, tau, a_r, b_r, alpha_r, beta_r))


@register_jitable
def _remainder(basis, tau, ft, f0x, f0v, f0p, fx, fv, fp, dx, dv, dp, j10, j11, j12, j20, j22):
    """The modes of N(t0 + tau, y0 + d) = f - f0 - J d - tau f_t, f the RHS at that stage."""
    return _in_modes(basis, fx - f0x - dv, fv - f0v - (j10 * dx + j11 * dv + j12 * dp),
                     fp - f0p - (j20 * dx + j22 * dp) - tau * ft)


@register_jitable(inline='always')
def _fit(dense, i, d1, d2, d3, d4, d5, d6):
    """Power coefficients of component i of the sextic through the increments d1..d6
    at theta = FIT_NODES."""
    for row in range(6):
        dense[row, i] = (SEXTIC[row, 0] * d1 + SEXTIC[row, 1] * d2 + SEXTIC[row, 2] * d3
                         + SEXTIC[row, 3] * d4 + SEXTIC[row, 4] * d5 + SEXTIC[row, 5] * d6)
    for row in range(6, dense.shape[0]):
        dense[row, i] = 0.0


@register_jitable(inline='always')
def _sextic_at(dense, i, theta):
    """Increment of component i of the sextic at theta."""
    return theta * (dense[0, i] + theta * (dense[1, i] + theta * (dense[2, i] + theta * (
        dense[3, i] + theta * (dense[4, i] + theta * dense[5, i])))))


@register_jitable
def valve_exprb_on(t, x, v, p, h, rtol, atol, pv, spec, piece, f0x, f0v, f0p,
                   j10, j11, j12, j20, j22, y1, dense):
    """One exprb43 step of at most h [s] from (t, (x, v, p)) on `piece` (a stop), given
    f and the Jacobian entries there: writes y1 and the dense rows (`dense.py`); returns
    (error norm, step size taken [s], the fraction of the step from which on it may be
    cut on its dense output: CUT_FROM where its sextic also holds the velocity to the
    velocity's own scale, else CUT_NEVER); the norm is inf for a non-finite step and
    NO_MODES where J has no oscillator pair to integrate (nothing written)."""
    r, lam, ok = contact_modes(j10, j11, j12, j20, j22)
    if not ok:
        return NO_MODES, h, CUT_NEVER
    h = min(h, OMEGA_H_MAX / abs(lam))
    e2 = j20 / (lam - j22)
    q = j10 + j11 * r - r * r
    er0 = -j12 / q
    vectors = (lam, e2, er0, er0 * r)
    # (Re c, Im c, c_r) -> 2 Re(c e) + c_r e_r, and its inverse
    m00, m01, m02 = 2.0, 0.0, er0
    m10, m11, m12 = 2.0 * lam.real, -2.0 * lam.imag, er0 * r
    m20, m21, m22 = 2.0 * e2.real, -2.0 * e2.imag, 1.0
    det = (m00 * (m11 * m22 - m12 * m21) - m01 * (m10 * m22 - m12 * m20)
           + m02 * (m10 * m21 - m11 * m20))
    scale = abs(m00) * (abs(m11) + abs(m12) * abs(m21)) + abs(m02) * (abs(m10) * abs(m21)
                                                                      + abs(m11) * abs(m20))
    if not (np.isfinite(det) and abs(det) > DEPENDENCE * scale):
        return NO_MODES, h, CUT_NEVER
    basis = (m00, m01, m02, m10, m11, m12, m20, m21, m22, 1.0 / det)
    ft = flow_slope(t, spec) / pv[kn.P_BETA_V]      # d(p')/dt; x' and v' have none
    ca, ra = _in_modes(basis, f0x, f0v, f0p)
    cb, rb = _in_modes(basis, 0.0, 0.0, ft)

    eighth, quarter, three_e, half, five_e, three_q, seven_e, full = phi1234_at_eighths(h * lam)
    (eighth_r, quarter_r, three_e_r, half_r, five_e_r, three_q_r, seven_e_r,
     full_r) = phi1234_at_eighths(h * r)

    # stage 2, at t + h/2
    dx, dv, dp = _increment(vectors, 0.5 * h, half, (ca, cb, 0j, 0j),
                            half_r, (ra, rb, 0.0, 0.0))
    fx, fv, fp = rhs_at(t + 0.5 * h, x + dx, v + dv, p + dp, spec, pv, piece)
    cd2, rd2 = _remainder(basis, 0.5 * h, ft, f0x, f0v, f0p, fx, fv, fp, dx, dv, dp,
                          j10, j11, j12, j20, j22)
    # stage 3, at t + h
    dx, dv, dp = _increment(vectors, h, full, (ca + cd2, cb, 0j, 0j),
                            full_r, (ra + rd2, rb, 0.0, 0.0))
    fx, fv, fp = rhs_at(t + h, x + dx, v + dv, p + dp, spec, pv, piece)
    cd3, rd3 = _remainder(basis, h, ft, f0x, f0v, f0p, fx, fv, fp, dx, dv, dp,
                          j10, j11, j12, j20, j22)
    # N(t + tau) ~ alpha tau^2 + beta tau^3 through D2 and D3
    inv_h2 = 1.0 / (h * h)
    c_beta, r_beta = 2.0 * (cd3 - 4.0 * cd2) * inv_h2 / h, 2.0 * (rd3 - 4.0 * rd2) * inv_h2 / h
    coefs = (ca, cb, (8.0 * cd2 - cd3) * inv_h2, c_beta)
    coefs_r = (ra, rb, (8.0 * rd2 - rd3) * inv_h2, r_beta)
    dx, dv, dp = _increment(vectors, h, full, coefs, full_r, coefs_r)
    ex, ev, ep = _increment(vectors, h, full, (0j, 0j, 0j, c_beta),
                            full_r, (0.0, 0.0, 0.0, r_beta))
    err = finish_step(x, v, p, x + dx, v + dv, p + dp, ex, ev, ep, f0v, fv, pv, rtol, atol, y1)
    if err == np.inf:
        return err, h, CUT_NEVER

    # the dense output: the sextic through the continuous solution at FIT_NODES
    d1x, d1v, d1p = _increment(vectors, 0.125 * h, eighth, coefs, eighth_r, coefs_r)
    d2x, d2v, d2p = _increment(vectors, 0.25 * h, quarter, coefs, quarter_r, coefs_r)
    d3x, d3v, d3p = _increment(vectors, 0.5 * h, half, coefs, half_r, coefs_r)
    d4x, d4v, d4p = _increment(vectors, 0.75 * h, three_q, coefs, three_q_r, coefs_r)
    d5x, d5v, d5p = _increment(vectors, 0.875 * h, seven_e, coefs, seven_e_r, coefs_r)
    _fit(dense, 0, d1x, d2x, d3x, d4x, d5x, dx)
    _fit(dense, 1, d1v, d2v, d3v, d4v, d5v, dv)
    _fit(dense, 2, d1p, d2p, d3p, d4p, d5p, dp)
    sx = atol[0] + rtol * max(abs(x), abs(y1[0]))
    sv = abs(lam) * sx                  # a velocity error as the lift error it makes
    sp = atol[2] + rtol * max(abs(p), abs(y1[2]))
    inv_sv_plain2 = 1.0 / (atol[1] + rtol * max(abs(v), abs(y1[1]))) ** 2
    fit_plain = 0.0
    for theta, phis, phis_r in ((FIT_CHECKS[0], three_e, three_e_r),
                                (FIT_CHECKS[1], five_e, five_e_r)):
        gx, gv, gp = _increment(vectors, theta * h, phis, coefs, phis_r, coefs_r)
        dev_x2 = (gx - _sextic_at(dense, 0, theta)) ** 2 / (sx * sx)   # squared, scaled
        dev_v2 = (gv - _sextic_at(dense, 1, theta)) ** 2                # squared [m^2/s^2]
        dev_p2 = (gp - _sextic_at(dense, 2, theta)) ** 2 / (sp * sp)
        err = max(err, np.sqrt((dev_x2 + dev_v2 / (sv * sv) + dev_p2) / 3.0))
        fit_plain = max(fit_plain, dev_x2 + dev_v2 * inv_sv_plain2 + dev_p2)
    return err, h, CUT_FROM if fit_plain <= 3.0 else CUT_NEVER
