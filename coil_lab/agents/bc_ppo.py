"""BC-initialised PPO: PPO's actor pre-trained on the guide's demonstrations, then ordinary PPO.

Before learning starts, :func:`pretrain_actor` records the guide driving
``DEMO_LAPS`` lap(s) of each training track (:func:`coil_lab.agents.bc.collect_demos`)
and fits the policy's mean action to the guide's normalised steering by
mean-squared error (Adam, ``EPOCHS`` passes, minibatches of 256, the policy's
own network). The critic and the exploration noise are left as PPO starts
them. The learner's observation has no guide suggestion: it is RL started
from an imitation of the guide, the usual way to use a demonstrator.
"""

from __future__ import annotations

import numpy as np

from coil_lab.agents.bc import collect_demos

DEMO_LAPS = 1
EPOCHS = 30
BATCH = 256
LEARNING_RATE = 1e-3


def pretrain_actor(model, guide: str, tracks, env_config: dict, seed: int = 0) -> dict:
    """Fit ``model``'s actor mean to ``guide`` on its demonstrations; returns the pairs and the final MSE."""
    import torch  # noqa: PLC0415 - heavy: torch

    demos = collect_demos(guide=guide, tracks=tracks, laps=DEMO_LAPS, seed=seed, config=env_config)
    policy = model.policy
    obs = torch.as_tensor(demos["observations"], dtype=torch.float32)
    target = torch.as_tensor(demos["actions"], dtype=torch.float32).reshape(-1, 1)
    params = list(policy.mlp_extractor.policy_net.parameters()) + list(policy.action_net.parameters())
    if getattr(policy, "share_features_extractor", True) is False:
        params += list(policy.pi_features_extractor.parameters())
    opt = torch.optim.Adam(params, lr=LEARNING_RATE)
    gen = torch.Generator().manual_seed(int(seed))
    n = len(obs)
    loss = torch.tensor(float("nan"))
    for _ in range(EPOCHS):
        order = torch.randperm(n, generator=gen)
        for start in range(0, n, BATCH):
            idx = order[start:start + BATCH]
            features = policy.extract_features(obs[idx], policy.pi_features_extractor)
            mean = policy.action_net(policy.mlp_extractor.forward_actor(features))
            loss = torch.mean((mean - target[idx]) ** 2)
            opt.zero_grad()
            loss.backward()
            opt.step()
    with torch.no_grad():
        features = policy.extract_features(obs, policy.pi_features_extractor)
        mse = float(torch.mean((policy.action_net(policy.mlp_extractor.forward_actor(features)) - target) ** 2))
    return {"pairs": int(n), "mse": mse, "mse_zero": float(np.mean(demos["actions"] ** 2))}
