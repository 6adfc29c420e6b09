"""COIL Lab: a 2D driving lab for Contextual Online Imitation Learning.

Importing the package registers the Gymnasium environments
``CoilLab/ConeTrack-v1`` (the paper world, the default) and
``CoilLab/ConeTrack-v0`` (the classic world, on its own tracks).
"""

from gymnasium.envs.registration import register, registry

__version__ = "0.2.0"

ENV_ID = "CoilLab/ConeTrack-v1"
CLASSIC_ENV_ID = "CoilLab/ConeTrack-v0"

if ENV_ID not in registry:
    register(id=ENV_ID, entry_point="coil_lab.env.cone_track:ConeTrackEnv")
if CLASSIC_ENV_ID not in registry:
    register(id=CLASSIC_ENV_ID, entry_point="coil_lab.env.cone_track:ConeTrackEnv",
             kwargs={"world": "classic", "tracks": "classic-train"})
