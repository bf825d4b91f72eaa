"""Adapters to files and viewers: parameter YAML, tables (Parquet/CSV), figures (no ROS)."""
