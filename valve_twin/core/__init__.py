"""Pure physics core: parameters, model equations, equilibria (numpy/scipy only, no ROS)."""
