"""``load_policy(spec)``: every kind of driver, loaded the same way.

Specs:

* ``guide:NAME`` — a guide (``guide:centre``, ``guide:racing``, ``guide:straights``,
  ``guide:noisy:0.2``, ``guide:noisy:0.2:7``, ``guide:random:3``; see
  :mod:`coil_lab.guides`).
* ``bc:PATH`` — a Behavioral Cloning model (``bc:models/bc.skops``).
* ``PATH`` (or ``model:PATH``) — any model file with its metadata beside it:
  an SB3 ``.zip`` (PPO / COIL / A2C / SAC / TD3 / DQN) or a BC ``.skops``; the
  extension may be left out (``models/coil``).

Every driver answers ``act(obs20, info) -> degrees``; a COIL model computes
its guides' suggestions itself from ``info["perception"]``. Pass ``env`` to
check that a model's observation layout matches that environment's — a
mismatch raises :class:`~coil_lab.env.LayoutMismatch` stating both layouts.
"""

from __future__ import annotations

from pathlib import Path

from coil_lab.agents.bc import BCDriver
from coil_lab.agents.model_driver import ModelDriver
from coil_lab.agents.modelfile import ModelFileError, check_world, find_model, layout_of, read_metadata
from coil_lab.agents.policy import Driver
from coil_lab.agents.residual import ResidualDriver
from coil_lab.env.wrappers import check_layout, env_layout
from coil_lab.guides import GUIDES, guide_from_spec, register_spec_loader


def _load_bc_guide(path: str):
    return BCDriver.load(path)


def _register_guides() -> None:
    """``bc:PATH`` guide specs are Behavioral Cloning models: guides cannot import agents, so agents says how."""
    register_spec_loader("bc", _load_bc_guide)


_register_guides()


def load_policy(spec: str, env=None, deterministic: bool = True) -> Driver:
    """A driver ready to use, from a spec string (see the module docstring)."""
    text = str(spec).strip()
    if text.startswith("guide:"):
        return guide_from_spec(text.split(":", 1)[1])
    if text.startswith("bc:"):
        driver = BCDriver.load(text[3:])
        _check(driver, env, text)
        return driver
    if text.startswith("model:"):
        text = text[len("model:"):]

    try:
        file = find_model(text)
    except ModelFileError as exc:
        if "regular file" in str(exc):  # it is there, but a FIFO or a device: say that, not "no such file"
            raise

        if text.split(":", 1)[0] in GUIDES and not Path(text).exists():
            raise ValueError(f"cannot load policy {text!r}: a guide is written guide:{text}") from None
        raise ValueError(f"cannot load policy {text!r}: expected guide:NAME, bc:PATH or a model file "
                         f"(PATH.zip / PATH.skops with PATH.json beside it), and {text} is none") from None
    meta = read_metadata(file)
    if meta["method"] == "bc" or file.suffix == ".skops":
        driver = BCDriver.load(file)
        _check(driver, env, text)
        return driver

    driver = ModelDriver.load(file, deterministic=deterministic, env=env)
    if isinstance(meta.get("residual"), dict):  # residual RL: the guide's suggestion + the model's correction

        return ResidualDriver.of(driver, meta["residual"], file)
    return driver


def _check(driver, env, what) -> None:
    if env is None:
        return

    check_layout(layout_of(driver.meta), env_layout(env), what=f"model {what}")
    check_world(driver.meta, env, what=f"model {what}")
