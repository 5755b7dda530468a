"""Kraft Raptor arm parameters (single YAML source of truth), generated URDF, and the robot_description publisher."""
