"""The Gymnasium environment, its reward and wrappers."""

from coil_lab.env.cone_track import ConeTrackEnv
from coil_lab.env.config import EnvConfig
from coil_lab.env.rewards import Reward, RewardConfig
from coil_lab.env.worlds import WORLDS, world_config, world_mismatch, world_name
from coil_lab.env.wrappers import (
    DiscreteSteering,
    DropInfo,
    GuideObservation,
    LayoutMismatch,
    NormalizedSteering,
    ObservationLayout,
    check_layout,
    env_layout,
)

__all__ = ["ConeTrackEnv", "DiscreteSteering", "DropInfo", "EnvConfig", "GuideObservation", "LayoutMismatch",
           "NormalizedSteering", "ObservationLayout", "Reward", "RewardConfig", "WORLDS", "check_layout", "env_layout",
           "world_config", "world_mismatch", "world_name"]
