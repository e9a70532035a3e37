"""Thin ROS 2 node wrappers around pdf_planner.core."""
