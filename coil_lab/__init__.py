"""COIL Lab: a 2D driving lab for Contextual Online Imitation Learning.

Importing the package registers the Gymnasium environment ``CoilLab/ConeTrack-v0``.
"""

from gymnasium.envs.registration import register, registry

__version__ = "0.1.0"

ENV_ID = "CoilLab/ConeTrack-v0"

if ENV_ID not in registry:
    register(id=ENV_ID, entry_point="coil_lab.env.cone_track:ConeTrackEnv")
