"""The online chatter detector of the valve (pure: time passed in, no ROS)."""
