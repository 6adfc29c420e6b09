"""The training stack's speed-ups change no number the agent sees or earns.

The training environment drops every info entry its logs do not read, and
every info but an episode's last (SB3 copies each step's info), the guide's suggestion is appended without array
calls, and torch's distribution checks are off while PPO learns. These tests
hold the observations, rewards and episode ends of the training stacks to the
values they had before those changes (the digests below were taken from the
code before them), and check that the slim info gives the same learning as the
full one.
"""

import hashlib
import json

import numpy as np
import pytest

from coil_lab.agents.envs import TRAINING_INFO, TRAINING_STEP_INFO, make_policy_env

# sha256 of 6,000 seeded steps of each training stack (observations, rewards, ends, the logged info at each
# episode's end), measured on the code before the throughput work of issue 17.
BEFORE = {
    "rl": "c02b9b9858b7271c57bcb01d48a0942f22b05cc6003f8f545c20dbaab40253ea",
    "coil": "9fb6f8ada4074304f8ecea975fb9e1ca0eebc34b5b66d08b17965e1a383ec2d0",
    "coil2": "9611820bef96e1d95a9259e64d3907a9c4c1abc4cb5c1df88763e7a27a44c444",
}
GUIDES = {"rl": [], "coil": ["centre"], "coil2": ["centre", "noisy:0.2"]}
NOISE = {"start_noise_m": 0.3, "start_noise_deg": 4.0}


def trajectory_digest(guides, steps=6000, seed=3, training=True) -> str:
    env = make_policy_env("train", guides, NOISE, training=training)
    rng = np.random.default_rng(seed)
    h = hashlib.sha256()
    obs, info = env.reset(seed=seed)
    h.update(obs.tobytes())
    a = 0.0
    ret, length = 0.0, 0
    for _ in range(steps):
        a = float(np.clip(0.9 * a + rng.normal(0, 0.15), -1, 1))
        obs, r, te, tr, info = env.step(np.array([a], np.float32))
        ret, length = ret + r, length + 1
        h.update(obs.tobytes())
        h.update(np.float64(r).tobytes())
        h.update(bytes([te, tr]))
        if te or tr:
            h.update(json.dumps({k: info.get(k) for k in TRAINING_INFO}).encode())
            episode = info["episode"] if training else {"r": round(ret, 6), "l": length}
            h.update(json.dumps({k: episode[k] for k in ("r", "l")}).encode())
            ret, length = 0.0, 0
            obs, info = env.reset()
            h.update(obs.tobytes())
    return h.hexdigest()


@pytest.mark.slow
@pytest.mark.parametrize("stack", sorted(BEFORE))
def test_training_stacks_give_the_trajectories_they_gave_before(stack):
    assert trajectory_digest(GUIDES[stack]) == BEFORE[stack]


def test_the_training_info_holds_what_the_logs_read_when_they_read_it_and_nothing_else():
    """The logs read an episode's last info; every other step's info holds only the car's pose and steering
    (learn's practising view reads them; SB3 copies each step's info)."""
    env = make_policy_env("kidney", ["centre"], training=True)
    _, info = env.reset(seed=0)
    assert info == {}
    for step in range(2000):
        _, _, te, tr, info = env.step(np.array([0.6], np.float32))
        if te or tr:
            break
        assert set(info) == set(TRAINING_STEP_INFO) and len(info["pose"]) == 3, step
    assert te or tr, "the episode should have ended (a crash, steering hard left)"
    assert set(info) == set(TRAINING_INFO) | set(TRAINING_STEP_INFO) | {"episode"}
    assert info["crash"] is not None and info["track"] == "kidney"


@pytest.mark.slow
def test_slim_and_full_info_give_the_same_learning(tmp_path, monkeypatch):
    """Tiny PPO runs with the slim training info and with the full info end with the same weights."""
    import torch

    import coil_lab.agents.envs as envs
    from coil_lab.agents.training import train_ppo
    from coil_lab.env.wrappers import DropInfo

    def weights(out):
        train_ppo("coil", ["centre"], steps=256, n_envs=1, vec="dummy", out=out, eval_tracks=None, progress=False,
                  tensorboard=False, seed=5, overrides={"n_steps": 128, "batch_size": 64, "n_epochs": 1})
        from stable_baselines3 import PPO

        model = PPO.load(str(out) + ".zip", device="cpu")  # our own file, just written: trusted here
        return {k: v.clone() for k, v in model.policy.state_dict().items()}

    slim = weights(tmp_path / "slim")
    monkeypatch.setattr(envs, "DropInfo", lambda env, keep=None, at_end_only=False, step_keys=(): DropInfo(env, keys=("perception",)))
    full = weights(tmp_path / "full")
    assert slim.keys() == full.keys()
    for k in slim:
        assert torch.equal(slim[k], full[k]), k
