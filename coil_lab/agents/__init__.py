"""Drivers: the policy interface, loading, training (BC, PPO, COIL) and model files with metadata."""

from coil_lab.agents.loading import load_policy
from coil_lab.agents.policy import Driver

__all__ = ["Driver", "load_policy"]
