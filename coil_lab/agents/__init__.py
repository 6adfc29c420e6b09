"""Drivers: the policy interface, training (BC, PPO, COIL) and model files with metadata."""
