"""A bounded action distribution for PPO and A2C: the Gaussian squashed by tanh (``policy_kwargs.squash_output``).

SB3's on-policy ``ActorCriticPolicy`` offers a bounded distribution only with
state-dependent exploration (gSDE), which also changes how the noise is drawn
(one noise matrix per rollout, scaled by the features). To change one thing at
a time, :class:`SquashedActorCriticPolicy` keeps everything of the plain policy
(the same networks, parameters and state dict, the same random draws) and only
puts ``tanh`` after the Gaussian: a sampled action is ``tanh(μ + σ·ε)``, always
inside [-1, 1], so no action is clipped and the mean cannot drift past the
bounds where clipped actions stop giving gradient. Its log-probability has the
change-of-variables term (SB3's ``SquashedDiagGaussianDistribution``, as SAC
uses); it has no closed-form entropy, so PPO's entropy loss is its sample
estimate. The deterministic action is ``tanh(μ)``.

A model file records ``squash_output: true`` in its policy's keyword arguments,
and :mod:`coil_lab.agents.safe_load` rebuilds this class from it.
"""

from __future__ import annotations

from stable_baselines3.common.distributions import SquashedDiagGaussianDistribution
from stable_baselines3.common.policies import ActorCriticPolicy


class SquashedActorCriticPolicy(ActorCriticPolicy):
    """``ActorCriticPolicy`` with a tanh-squashed Gaussian (``squash_output=True``); with ``False`` it is the plain one."""

    def __init__(self, *args, squash_output: bool = True, **kwargs) -> None:
        kwargs.pop("use_sde", None)
        super().__init__(*args, **kwargs)
        if squash_output:
            self.action_dist = SquashedDiagGaussianDistribution(int(self.action_space.shape[0]))
            self._squash_output = True

    def _get_constructor_parameters(self) -> dict:
        data = super()._get_constructor_parameters()
        data["squash_output"] = self._squash_output
        return data


def policy_for(policy_kwargs: dict | None):
    """What SB3's constructor takes as ``policy`` for these keyword arguments: the class above when they ask for
    ``squash_output``, ``"MlpPolicy"`` otherwise (so every earlier run builds exactly what it built before)."""
    return SquashedActorCriticPolicy if (policy_kwargs or {}).get("squash_output") else "MlpPolicy"
