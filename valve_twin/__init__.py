"""valve_twin: digital twin of a hydraulic shock-absorber pressure-relief valve.

Importing the package imports nothing heavy: no rclpy, numba, rerun or mcap.
"""

__version__ = '0.1.0'
