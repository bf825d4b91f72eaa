"""Thin rclpy shells around the pure core; the only layer that imports rclpy."""
