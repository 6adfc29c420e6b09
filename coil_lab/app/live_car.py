"""A display car driven by a learner's newest weights: deterministic, on a track the learner never trains on.

:class:`LiveCar` rebuilds the learner's actor once from the metadata its
learner sent (:class:`~coil_lab.agents.numpy_actor.NumpyActor`: its layers and
activation, no code loaded; the same mean action as SB3's ``predict``, to 1e-8)
and then only copies the newest weights into it (:meth:`LiveCar.take_weights`),
so the car always drives the latest update.
It steps a :class:`~coil_lab.app.car_run.CarRun` of its own; after a crash or
its last lap the car coasts a moment and starts again.

For a COIL learner it also measures *listening* as the ``listening`` study does:
the influence of the guide's input on the steering, ``|dA/dG|`` in degrees
per degree (:class:`~coil_lab.agents.influence.InfluenceProbe`), at every step
of the display drive, averaged per update: :attr:`LiveCar.influence` holds
``(steps trained, mean °/°)`` for each update it drove.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from coil_lab.agents.influence import InfluenceProbe, has_guide_input
from coil_lab.agents.model_driver import ModelDriver
from coil_lab.agents.modelfile import layout_of
from coil_lab.agents.numpy_actor import NumpyActor
from coil_lab.app.car_run import CarRun
from coil_lab.app.driver_choices import DriverChoice
from coil_lab.env import EnvConfig

RESTART_STEPS = 30  # control steps of coasting after a crash or the last lap, then a new episode


def _live_driver(base):
    """A :class:`~coil_lab.agents.model_driver.ModelDriver` whose network is a NumpyActor (its own ``predict``)."""

    class LiveDriver(base):
        def predict(self, x):
            return self.model.predict(np.asarray(x, dtype=np.float32).reshape(-1))[0]

    return LiveDriver


class LiveCar:
    """One learner's display car (``handle``: its :class:`~coil_lab.agents.learner.LearnerHandle`)."""

    def __init__(self, handle, track, colour, label: str, seed: int = 0) -> None:
        self.handle = handle
        self.track = track
        self.colour = colour
        self.label = label
        self.seed = seed
        self.run: CarRun | None = None
        self.driver = None
        self.update: int | None = None  # the update whose weights it drives
        self.update_steps = 0  # ... and the steps that update had trained on
        self.updates_driven: list[int] = []
        self.influence: list[tuple[int, float]] = []
        self._probe = None
        self._sum = 0.0
        self._n = 0
        self.error: str | None = None

    @property
    def ready(self) -> bool:
        return self.run is not None

    def _build(self, meta: dict) -> None:
        path = Path(self.handle.spec["out"] + ".zip")
        pk = (meta.get("hyperparameters") or {}).get("policy_kwargs") or {}
        action = meta["action"]
        policy = NumpyActor(layout_of(meta).size, str(pk.get("activation_fn", "tanh")), bool(pk.get("squash_output")),
                            float(action.get("low", -1.0)), float(action.get("high", 1.0)))
        policy.load(self.handle.weights["weights"])
        self.driver = _live_driver(ModelDriver)(policy, meta, path, deterministic=True)
        config = EnvConfig.from_dict(meta["env"]["config"]) if meta.get("env", {}).get("config") else None
        kind = meta.get("method", "model")
        choice = DriverChoice(f"live:{self.handle.name}", self.label, self.driver,
                              guide_names=list(self.driver.layout.guides), kind="coil" if kind == "coil" else "rl")
        self.run = CarRun(self.track, choice, self.colour, config=config, seed=self.seed,
                          guides=list(self.driver.layout.guides) or None)
        self._probe = InfluenceProbe(self.driver) if has_guide_input(self.driver) else None

    def take_weights(self) -> bool:
        """Load the learner's newest weights when they are newer than the car's; True when it did."""
        w = self.handle.weights
        if w is None or w["update"] == self.update or self.handle.meta is None:
            return False
        try:
            if self.driver is None:
                self._build(self.handle.meta)
            self.driver.model.load(w["weights"])
        except Exception as exc:  # noqa: BLE001 - the car says why it cannot drive; the app goes on
            self.error = f"cannot drive its policy: {' '.join(str(exc).split())}"[:200]
            return False
        self._close_update()
        self.update, self.update_steps = int(w["update"]), int(w["steps"])
        self.updates_driven.append(self.update)
        return True

    def _close_update(self) -> None:
        if self._n and self.update is not None:
            self.influence.append((self.update_steps, self._sum / self._n))
        self._sum, self._n = 0.0, 0

    def step(self, n: int) -> None:
        """``n`` control steps: drive, measure the guide's influence (COIL), restart after an ending."""
        run = self.run
        if run is None:
            return
        for _ in range(n):
            if run.running:
                run.step()
                if self._probe is not None and self.driver.last_input is not None:
                    _, sens, _ = self._probe.measure(self.driver.last_input)
                    self._sum += float(np.abs(sens[0]))
                    self._n += 1
            else:
                run.step()  # it coasts
                if run.ended_steps >= RESTART_STEPS:
                    run.reset()

    @property
    def listening_now(self) -> float | None:
        """The guide's influence (°/°) on this update's drive so far, else the last update's."""
        if self._n:
            return self._sum / self._n
        return self.influence[-1][1] if self.influence else None

    def close(self) -> None:
        if self.run is not None:
            self.run.close()
