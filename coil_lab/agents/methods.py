"""The ways to train with a guide besides COIL, as :func:`coil_lab.agents.training.train` runs them.

=============  ==========================================================  =======================
method         how the guide is used                                        model file says
=============  ==========================================================  =======================
``ppo``        not at all (the paper's RL)                                  ppo
``coil``       its suggestion is part of the observation (the paper)        coil
``bc-ppo``     the actor is pre-trained on its demonstrations, then PPO     ppo (+ training_method)
``jsrl``       it drives the first part of each episode (:mod:`.jsrl`)      ppo (+ training_method)
``residual``   the action is its suggestion + a learned correction          coil + ``residual``
=============  ==========================================================  =======================

DAgger with the Random Forest is not PPO: :mod:`coil_lab.agents.dagger`
(``train --method dagger``). Each method's first guide spec (default
``centre``) is the guide it uses.
"""

from __future__ import annotations

from coil_lab.agents.bc_ppo import pretrain_actor
from coil_lab.agents.jsrl import JumpStartWrap
from coil_lab.agents.residual import SCALE, ResidualWrap

TRAINED = ("ppo", "coil", "bc-ppo", "jsrl", "residual")
GUIDED = ("coil", "bc-ppo", "jsrl", "residual")


def observation_guides(method: str, guides) -> tuple[str, ...]:
    """The guides whose suggestions the learner's observation holds."""
    return tuple(guides) if method in ("coil", "residual") else ()


def training_wrap(method: str, guides):
    """The wrapper between the guide observation and the steering in training environments (None: none)."""
    if method == "jsrl":
        return JumpStartWrap(guides[0])
    return evaluation_wrap(method)


def evaluation_wrap(method: str):
    """The wrapper of the environment the trained policy drives alone (the residual keeps its guide)."""
    if method == "residual":
        return ResidualWrap()
    return None


def metadata(method: str) -> dict:
    """What the model file records for ``method`` (``method`` as the loaders know it, and extras)."""
    if method in ("bc-ppo", "jsrl"):
        return {"method": "ppo", "training_method": method}
    if method == "residual":
        return {"method": "coil", "training_method": method, "residual": {"scale": SCALE}}
    return {"method": method}


def before_learning(model, config) -> dict | None:
    """Anything a method does to a fresh model before PPO learns (BC pre-training); its figures, or None."""
    if config.method != "bc-ppo":
        return None

    return pretrain_actor(model, config.guides[0], config.tracks, config.env_config, seed=config.seed)
