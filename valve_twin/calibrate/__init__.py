"""Calibration of the valve model from bench recordings (pure: no rclpy).

`rig_data` reads a rig recording (a table or a ROS 2 recording) into SI arrays,
`synthetic_rig` makes rig recordings from chosen true parameters with a sensor model, and
`rig_files` writes them as tables and bags. The input contract is docs/calibration.md.
"""
