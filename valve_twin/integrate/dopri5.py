"""DOPRI5: the explicit Dormand-Prince 5(4) pair with Shampine's dense output.

Pure module (constants only). Order 5 with an embedded order-4 estimate, seven stages
of which the last is f at the solution, and a continuous extension of order 4 (Hairer,
Norsett & Wanner, Solving ODEs I, Sec. II.5 and II.6; Shampine 1986). Its stability
function is R(z) = sum_{k<=5} z^k / k! + z^6 / 600: the region reaches -3.3 on the negative
real axis, and on the imaginary axis |R(iy)| is 1.003 at y = 1.5 and 1.44 at y = 3, so it
is for the non-stiff parts of a trajectory only (`valve_stepper`).

Stages k_i = f(t + c_i h, y + h sum_j a_ij k_j); y1 = y + h sum_i b_i k_i, and k_7 is f at
(t + h, y1); error estimate h sum_i e_i k_i; dense output, in Hairer's form::

    y(theta) = y + theta (dy + (1 - theta)(d0 + theta (d1 + (1 - theta) d2))),
    dy = y1 - y, d0 = h k1 - dy, d1 = dy - h k7 - d0, d2 = h sum_i dd_i k_i

(`valve_dopri5` stores it in the power basis of `dense.py`).
"""

ORDER = 5              # order of the solution; the embedded estimate has order 4
N_FEV_PER_STEP = 7     # no first-same-as-last reuse: every attempt evaluates f seven times

C2, C3, C4, C5 = 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0      # c_6 = c_7 = 1
A21 = 1.0 / 5.0
A31, A32 = 3.0 / 40.0, 9.0 / 40.0
A41, A42, A43 = 44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0
A51, A52, A53, A54 = 19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0
A61, A62, A63, A64, A65 = (9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0,
                           -5103.0 / 18656.0)
B1, B3, B4, B5, B6 = 35.0 / 384.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0
E1, E3, E4, E5, E6, E7 = (71.0 / 57600.0, -71.0 / 16695.0, 71.0 / 1920.0, -17253.0 / 339200.0,
                          22.0 / 525.0, -1.0 / 40.0)
DD1, DD3, DD4, DD5, DD6, DD7 = (-12715105075.0 / 11282082432.0, 87487479700.0 / 32700410799.0,
                                -10690763975.0 / 1880347072.0,
                                701980252875.0 / 199316789632.0,
                                -1453857185.0 / 822651844.0, 69997945.0 / 29380423.0)
