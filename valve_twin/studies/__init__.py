"""The paper's figures and tables, and parameter studies (pure: no ROS)."""
