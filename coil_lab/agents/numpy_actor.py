"""A PPO / A2C actor's deterministic action in numpy: the display cars of Learn mode drive with it.

:class:`NumpyActor` holds the actor's layers (``mlp_extractor.policy_net.*``
and ``action_net``, the tensors a learner sends after each update) as float32
arrays and computes the policy's mean action, clipped to the action bounds (or
squashed by tanh for a squashed policy), as SB3's ``predict(deterministic=True)``
does. It has the few members :class:`~coil_lab.agents.model_driver.ModelDriver` and
:class:`~coil_lab.agents.influence.InfluenceProbe` use (``observation_space``,
``predict``, ``set_training_mode``), so a live car is a plain model driver.
A forward pass of one row costs microseconds, where SB3's ``predict`` builds a
torch distribution each time (about 2 ms a step here): the window stays smooth
while its learners take the CPU.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

ACTIVATIONS = {"tanh": np.tanh, "relu": lambda x: np.maximum(x, 0.0)}


class NumpyActor:
    """The mean action of an MLP actor (layers of ``policy_net``, then ``action_net``)."""

    def __init__(self, observation_size: int, activation: str = "tanh", squash: bool = False,
                 low: float = -1.0, high: float = 1.0) -> None:
        if activation not in ACTIVATIONS:
            raise ValueError(f"activation {activation!r}: one of {', '.join(ACTIVATIONS)}")
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(int(observation_size),), dtype=np.float32)
        self.action_space = spaces.Box(low, high, shape=(1,), dtype=np.float32)
        self.activation = ACTIVATIONS[activation]
        self.squash = bool(squash)
        self.low, self.high = float(low), float(high)
        self.layers: list[tuple[np.ndarray, np.ndarray]] = []
        self.head: tuple[np.ndarray, np.ndarray] | None = None

    def load(self, weights: dict) -> None:
        """Take an actor's tensors (name -> array, as :func:`coil_lab.agents.learner._actor_weights` sends)."""
        hidden = sorted({int(k.split(".")[2]) for k in weights if k.startswith("mlp_extractor.policy_net.")
                         and k.endswith(".weight")})
        layers = [(np.asarray(weights[f"mlp_extractor.policy_net.{i}.weight"], dtype=np.float32),
                   np.asarray(weights[f"mlp_extractor.policy_net.{i}.bias"], dtype=np.float32)) for i in hidden]
        head = (np.asarray(weights["action_net.weight"], dtype=np.float32),
                np.asarray(weights["action_net.bias"], dtype=np.float32))
        size = self.observation_space.shape[0]
        for w, b in layers + [head]:
            if w.ndim != 2 or w.shape[1] != size or b.shape != (w.shape[0],):
                raise ValueError(f"the actor's layer {w.shape} does not take {size} inputs")
            size = w.shape[0]
        self.layers, self.head = layers, head

    def set_training_mode(self, mode: bool) -> None:  # a driver never trains
        pass

    def predict(self, observation, deterministic: bool = True):
        if self.head is None:
            raise RuntimeError("the actor has no weights yet")
        x = np.asarray(observation, dtype=np.float32)
        single = x.ndim == 1
        x = x.reshape(-1, self.observation_space.shape[0])
        for w, b in self.layers:
            x = self.activation(x @ w.T + b)
        w, b = self.head
        out = x @ w.T + b
        out = np.tanh(out) if self.squash else np.clip(out, self.low, self.high)
        return (out[0] if single else out), None
