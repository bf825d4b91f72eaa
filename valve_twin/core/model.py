"""The valve model as a (rhs, jacobian) pair over numpy arrays, built from `ValveParams`.

Pure module (numpy only). `ValveModel.rhs(y, q)` and `ValveModel.jacobian(y, q)` accept a
state of shape (3,) or (3, ...) and broadcast over the trailing axes (vectorised); the
numba-compiled counterparts live in `valve_twin.core.compiled`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import NDArray

from valve_twin.core import kernels as kn
from valve_twin.core.params import DISCHARGE_LAWS, LPM, ValveParams


Array = NDArray[np.float64]


def lpm_to_si(q_lpm: float | Array) -> float | Array:
    """Flow rate L/min -> m^3/s."""
    return q_lpm * LPM


def si_to_lpm(q: float | Array) -> float | Array:
    """Flow rate m^3/s -> L/min."""
    return q / LPM


def pack(params: ValveParams) -> Array:
    """Pack the parameters into the flat float64 vector the kernels read (layout in kernels)."""
    pv = np.zeros(kn.N_PACKED)
    pv[kn.P_MASS] = params.mass
    pv[kn.P_K] = params.spring_stiffness
    pv[kn.P_KI] = params.impact_stiffness
    pv[kn.P_C] = params.damping
    pv[kn.P_F0] = params.pretension
    pv[kn.P_AP] = params.pressure_area
    pv[kn.P_AB] = params.bleed_area
    pv[kn.P_CDV] = params.cd_valve_max
    pv[kn.P_CDB] = params.cd_bleed_max
    pv[kn.P_CF] = params.momentum_coefficient
    pv[kn.P_RHO] = params.density
    pv[kn.P_BETA_V] = params.compressibility * params.control_volume
    pv[kn.P_NU] = params.viscosity
    pv[kn.P_X1] = params.lift_min
    pv[kn.P_X2] = params.lift_max
    pv[kn.P_S] = params.perimeter
    pv[kn.P_LAW] = float(DISCHARGE_LAWS.index(params.discharge_law))
    pv[kn.P_LCRIT] = params.critical_flow_number
    pv[kn.P_PREG] = params.pressure_regularisation
    pv[kn.P_DHB] = math.sqrt(4.0 * params.bleed_area / math.pi)
    pv[kn.P_UREG] = math.sqrt(2.0 * params.pressure_regularisation / params.density)
    pv[kn.P_INV_RHO] = 1.0 / params.density
    pv[kn.P_INV_PREG] = 1.0 / params.pressure_regularisation
    pv[kn.P_INV_MASS] = 1.0 / params.mass
    pv[kn.P_INV_BETA_V] = 1.0 / pv[kn.P_BETA_V]
    pv[kn.P_GAIN_FM] = 2.0 * params.momentum_coefficient / params.pressure_area
    return pv


@dataclasses.dataclass(frozen=True)
class ValveModel:
    """The valve ODE y' = f(y, q) for one parameter set; q is the flow rate [m^3/s]."""

    params: ValveParams = dataclasses.field(default_factory=ValveParams)

    def __post_init__(self) -> None:
        object.__setattr__(self, 'pv', pack(self.params))

    pv: Array = dataclasses.field(init=False, repr=False, compare=False)

    def rhs(self, y: Array, q: float | Array) -> Array:
        """f(y, q) with the shape of y: (x' [m/s], v' [m/s^2], p' [Pa/s])."""
        y = np.asarray(y, dtype=float)
        return np.stack(np.broadcast_arrays(*kn.derivatives(y[0], y[1], y[2], q, self.pv)))

    def jacobian(self, y: Array, q: float | Array = 0.0) -> Array:
        """df/dy, shape (3, 3) + y.shape[1:]; independent of q."""
        y = np.asarray(y, dtype=float)
        j10, j11, j12, j20, j22 = np.broadcast_arrays(
            *kn.jacobian_entries(y[0], y[1], y[2], self.pv))
        jac = np.zeros((3, 3) + j10.shape)
        jac[0, 1] = 1.0
        jac[1, 0], jac[1, 1], jac[1, 2] = j10, j11, j12
        jac[2, 0], jac[2, 2] = j20, j22
        return jac

    def flows(self, y: Array) -> tuple[Array, Array]:
        """Valve flow Q_v and bleed flow Q_b [m^3/s] at state y."""
        y = np.asarray(y, dtype=float)
        q_v, q_b = kn.fluid_terms(y[0], y[2], self.pv)[:2]
        return q_v, q_b

    def net_force(self, y: Array) -> Array:
        """Net force on the poppet [N] (m v')."""
        y = np.asarray(y, dtype=float)
        return kn.net_force(y[0], y[1], y[2], self.pv)

    def residual_scaled(self, y: Array, q: float) -> float:
        """Dimensionless |f(y)|: max of |v| / (stroke * omega_n), force and flow imbalance.

        Force imbalance is m |v'| over the sum of the magnitudes of the forces; flow
        imbalance is beta V |p'| over |q| + |Q_v| + |Q_b|. Zero exactly at an equilibrium.
        """
        y = np.asarray(y, dtype=float)
        x, v, p = y
        pv = self.pv
        q_v, q_b, f_m = kn.fluid_terms(x, p, pv)[:3]
        f_i = kn.impact_force(x, pv)[0]
        force_terms = (pv[kn.P_C] * v, pv[kn.P_K] * x, pv[kn.P_AP] * p, f_m, f_i, pv[kn.P_F0])
        force_scale = sum(abs(f) for f in force_terms) or 1.0
        flow_scale = (abs(q) + abs(q_v) + abs(q_b)) or 1.0
        omega = math.sqrt(self.params.spring_stiffness / self.params.mass) or 1.0
        dx, dv, dp = self.rhs(y, q)
        return max(abs(dx) / (self.params.stroke * omega),
                   abs(dv) * pv[kn.P_MASS] / force_scale,
                   abs(dp) * pv[kn.P_BETA_V] / flow_scale)
