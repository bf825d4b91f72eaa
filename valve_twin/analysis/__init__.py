"""Stability analysis of the valve's equilibria: branches over flow, Hopf points, Hopf curves.

Pure package (numpy + scipy, no ROS). `equilibrium_branch` follows the full model's
equilibrium over a set of flows with the eigenvalues of its analytic Jacobian;
`hopf_points` locates the flows where the leading complex pair crosses the imaginary axis;
`hopf_curve` repeats that as a second parameter varies. See docs/stability.md.
"""

from valve_twin.analysis.bifurcation import (Branch, equilibrium_branch, HopfCurve,
                                             HopfPoint, hopf_curve, hopf_points,
                                             RegimeChange, regime_changes)

__all__ = ['Branch', 'equilibrium_branch', 'HopfCurve', 'HopfPoint', 'hopf_curve',
           'hopf_points', 'RegimeChange', 'regime_changes']
