"""Integrators of the valve ODE (pure: numpy/scipy/numba, no ROS)."""
