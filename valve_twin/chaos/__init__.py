"""Chaos indicators for any ODE given as (f, J): Lyapunov spectrum, SALI, spectra.

Pure and valve-agnostic (numpy, scipy; the stiff tangent integration of
`valve_twin.integrate.tangent_flow`).
"""

from valve_twin.chaos.lyapunov import (LyapunovResult, finite_time_exponents,
                                       largest_exponent, lyapunov_spectrum,
                                       lyapunov_spectrum_of)
from valve_twin.chaos.sali import SaliResult, sali, sali_of

__all__ = ['LyapunovResult', 'SaliResult', 'finite_time_exponents', 'largest_exponent',
           'lyapunov_spectrum', 'lyapunov_spectrum_of', 'sali', 'sali_of']
