"""Pinocchio rigid-body model of the Raptor arm, underwater effects, fixed-step plant and the sim_plant node."""
