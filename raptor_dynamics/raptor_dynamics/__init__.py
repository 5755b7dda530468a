"""Pinocchio model of the Raptor arm, underwater effects, fixed-step plant, the sim_plant node."""
