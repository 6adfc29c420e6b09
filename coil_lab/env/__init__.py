"""The Gymnasium environment, its reward and wrappers."""

from coil_lab.env.cone_track import ConeTrackEnv, EnvConfig
from coil_lab.env.rewards import Reward, RewardConfig

__all__ = ["ConeTrackEnv", "EnvConfig", "Reward", "RewardConfig"]
