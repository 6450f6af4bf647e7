"""Perception from the robot's own ray scans: the memory grid and moving-obstacle tracks."""
