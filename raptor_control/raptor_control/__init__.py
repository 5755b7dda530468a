"""Sliding-mode tracking controllers, velocity observers and the smc_controller node."""
