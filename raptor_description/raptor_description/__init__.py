"""Kraft Raptor arm parameters (one YAML source), generated URDF, robot_description publisher."""
