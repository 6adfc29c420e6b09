"""One hyperparameter table: ``train --set`` (the CLI) and training (the API) accept and refuse the same keys."""

from __future__ import annotations

import json

import pytest

from coil_lab.agents import hyperparams
from coil_lab.agents.training import hyperparameters
from coil_lab.cli import UserError
from coil_lab.cli.args import check_overrides, parse_overrides

# A value in range for each key of the table (the test fails when a key is added without one).
GOOD = {"learning_rate": 1e-4, "n_steps": 64, "batch_size": 32, "n_epochs": 2, "gamma": 0.98, "gae_lambda": 0.9,
        "clip_range": 0.1, "clip_range_vf": None, "normalize_advantage": False, "ent_coef": 0.01, "vf_coef": 0.4,
        "max_grad_norm": 0.5, "target_kl": 0.02, "buffer_size": 5000, "learning_starts": 10, "tau": 0.01,
        "train_freq": 2, "gradient_steps": -1, "target_update_interval": 2, "policy_delay": 3,
        "target_policy_noise": 0.1, "target_noise_clip": 0.3, "exploration_fraction": 0.2,
        "exploration_initial_eps": 0.9, "exploration_final_eps": 0.05, "log_std_init": -1.0, "net_arch": [32, 32],
        "activation_fn": "relu", "squash_output": True, "lr_schedule": "linear"}


def _cli_accepts(key, value, algo) -> bool:
    try:
        check_overrides({key: value}, algo)
    except UserError:
        return False
    return True


def _training_accepts(key, value, algo) -> bool:
    try:
        hyperparameters(algo, "fast", {key: value})
    except ValueError:
        return False
    return True


def test_every_key_has_a_sample_value():
    assert set(GOOD) == set(hyperparams.TABLE)


@pytest.mark.parametrize("algo", hyperparams.ALGOS)
def test_cli_and_training_read_the_same_table(algo):
    for key in [*hyperparams.TABLE, "not_a_key"]:
        value = GOOD.get(key, 1)
        accepted = _cli_accepts(key, value, algo)
        assert accepted == _training_accepts(key, value, algo), (key, algo)
        assert accepted == (algo in hyperparams.TABLE.get(key, (None, ()))[1]), (key, algo)
        if key != "not_a_key":
            bad = "x" if key != "activation_fn" else "sigmoid"
            assert not _cli_accepts(key, bad, algo) and not _training_accepts(key, bad, algo), (key, algo)


def test_tau_for_sac_reaches_the_algorithm():
    assert hyperparameters("sac", "fast", {"tau": 0.01})["tau"] == 0.01
    assert check_overrides(parse_overrides(["tau=0.01"]), "sac") == {"tau": 0.01}


def test_unknown_key_is_refused_in_one_line_naming_it_and_the_algorithm():
    with pytest.raises(UserError) as exc:
        check_overrides(parse_overrides(["taux=0.01"]), "sac")
    msg = str(exc.value)
    assert "\n" not in msg and "taux" in msg and "sac" in msg and "tau" in msg  # the known keys follow
    with pytest.raises(ValueError) as exc:
        hyperparameters("ppo", "fast", {"tau": 0.01})
    msg = str(exc.value)
    assert "\n" not in msg and "tau" in msg and "ppo" in msg and "sac" in msg


def test_values_come_back_in_sb3_types():
    hp = hyperparameters("ppo", "fast", {"n_steps": 128.0, "gamma": 1, "net_arch": [8]})
    assert hp["n_steps"] == 128 and isinstance(hp["n_steps"], int)
    assert hp["gamma"] == 1.0 and isinstance(hp["gamma"], float)
    assert hp["policy_kwargs"]["net_arch"] == {"pi": [8], "vf": [8]}
    with pytest.raises(ValueError, match="magnitude"):
        hyperparameters("ppo", "fast", {"learning_rate": 1e300})
    with pytest.raises(ValueError, match="qf"):
        hyperparameters("sac", "fast", {"net_arch": {"pi": [8], "vf": [8]}})


@pytest.mark.slow
def test_train_set_tau_with_sac_trains_records_it_and_resumes(tmp_path, capsys):
    from coil_lab.cli import main

    out = tmp_path / "sac"
    rc = main(["train", "--method", "coil", "--algo", "sac", "--set", "tau=0.01", "--set", "learning_starts=20",
               "--steps", "60", "--n-envs", "1", "--vec", "dummy", "--eval-tracks", "none", "--no-progress",
               "-o", str(out)])
    assert rc == 0
    meta = json.loads((tmp_path / "sac.json").read_text())
    assert meta["hyperparameters"]["tau"] == 0.01
    # its checkpoint holds every optimizer SAC has (it once crashed on PPO's policy.optimizer) and resumes
    from coil_lab.agents.resume_state import load_resume_state

    state = load_resume_state(tmp_path / "sac.run" / "checkpoints" / "last.resume.pt")
    assert {"actor.optimizer", "critic.optimizer", "ent_coef_optimizer"} <= set(state["optimizers"])
    assert set(state["variables"]) == {"log_ent_coef"}
    rc = main(["train", "--method", "coil", "--algo", "sac", "--set", "tau=0.01", "--set", "learning_starts=20",
               "--steps", "90", "--n-envs", "1", "--vec", "dummy", "--eval-tracks", "none", "--no-progress",
               "--resume", "-o", str(out)])
    assert rc == 0 and "replay buffer" not in capsys.readouterr().err  # it is in the checkpoint now
