"""Which drivers the app offers, their one name and one colour, loading them with a clear fallback.

A driver spec is anything :func:`coil_lab.agents.load_policy` accepts, plus
short names the app knows:

========  ===============================================================
spec      driver (its name everywhere in the app)
========  ===============================================================
coil      **COIL** — PPO with the guide's suggestion in its input (``models/coil.zip``)
ppo, rl   **RL** — PPO without the guide (``models/ppo.zip``)
bc, oil   **OIL** — Behavioral Cloning of the guide (``models/bc.skops``)
guide     **Guide (centre)**; ``guide:NAME`` any guide spec, named **Guide (NAME)**
human     **You**, at the keyboard (or a gamepad)
========  ===============================================================

A model file is named after its kind and file: **COIL · mymodel**. Each
driver has one colour (:func:`coil_lab.ui.palette.driver_colour`): COIL
orange, RL sky blue, OIL magenta, you violet, and the guides green — green
is never anybody else's.

When a model file is missing (nothing trained or shipped yet) or cannot be
loaded, the centre guide drives instead and the app shows why on screen —
it never refuses to open (``--record`` does refuse: a recording must show the
driver asked for).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from coil_lab.agents import load_policy
from coil_lab.agents.modelfile import ModelFileError, check_world, trained_config
from coil_lab.guides import DEFAULT_GUIDE, guide_from_spec
from coil_lab.tracks.library import PROJECT_ROOT

# Short name -> (kind, candidate specs tried in order).
SHORT = {
    "coil": ("coil", ["models/coil.zip"]),
    "ppo": ("rl", ["models/ppo.zip", "models/rl.zip"]),
    "rl": ("rl", ["models/ppo.zip", "models/rl.zip"]),
    "bc": ("oil", ["bc:models/bc.skops"]),
    "oil": ("oil", ["bc:models/bc.skops"]),
    "guide": ("guide", ["guide:centre"]),
}
KIND_NAMES = {"coil": "COIL", "rl": "RL", "oil": "OIL", "human": "You"}
KIND_BLURBS = {  # what each kind is, in a few words (the legend; the help says more)
    "coil": "PPO + the guide's advice",
    "rl": "PPO, no guide",
    "oil": "imitates the guide (BC)",
    "guide": "hand-written",
    "human": "",
    "model": "a model file",
}
HUMAN = ("human", "you", "me", "keyboard")

MENU = ["coil", "ppo", "bc", "guide:centre", "guide:racing", "guide:straights", "guide:noisy:0.2:0",
        "guide:random:0", "human"]


def guide_label(spec: str) -> str:
    """``centre`` -> "Guide (centre)"; ``noisy:0.2:0`` -> "Guide (noisy 0.2)"."""
    parts = spec.split(":")
    name = parts[0]
    if name == "noisy" and len(parts) > 1:
        name = f"noisy {parts[1]}"
    return f"Guide ({name})"


def menu_label(spec: str) -> str:
    """The name a spec gets in the menus (the same name the car has once loaded)."""
    low = spec.lower()
    if low in HUMAN:
        return "You"
    if low in SHORT:
        kind = SHORT[low][0]
        return KIND_NAMES.get(kind) or guide_label(DEFAULT_GUIDE)
    if low.startswith("guide:"):
        return guide_label(spec.split(":", 1)[1])
    return Path(spec.split(":", 1)[-1]).name


@dataclass
class DriverChoice:
    """A loaded driver: ``driver`` is None for the human; ``note`` says why a fallback was used."""

    spec: str
    label: str  # its one name
    driver: object | None
    note: str | None = None
    is_human: bool = False
    guide_names: list = field(default_factory=list)
    kind: str = "guide"  # coil | rl | oil | guide | human | model
    guide: str | None = None  # for a guide: its spec (colours it)

    @property
    def blurb(self) -> str:
        return KIND_BLURBS.get(self.kind, "")


def human_choice(spec: str = "human") -> DriverChoice:
    return DriverChoice(spec, "You", None, is_human=True, kind="human")


def _resolve_path(spec: str) -> str:
    """A model path relative to the working directory, else to the project root."""
    prefix, sep, rest = spec.partition(":")
    path = rest if sep and prefix in ("bc", "ppo", "coil", "sb3", "model") else spec
    if os.path.exists(path) or not (path.endswith((".zip", ".skops", ".pkl", ".joblib")) or "/" in path):
        return spec
    candidate = PROJECT_ROOT / path
    if candidate.exists():
        return spec.replace(path, str(candidate)) if sep else str(candidate)
    return spec


def _model_path(spec: str) -> str | None:
    prefix, sep, rest = spec.partition(":")
    if sep and prefix in ("bc", "ppo", "coil", "sb3", "model"):
        return rest
    if spec.endswith((".zip", ".skops")):
        return spec
    return None


def with_subject(subject: str, message: str) -> str:
    """``"subject: message"``, unless the message already names the subject (no "x.zip: x.zip: ...")."""
    message = str(message).strip()
    stem = Path(subject.split(":", 1)[-1]).name
    if subject in message or (stem and stem in message):
        return message
    return f"{subject}: {message}"


def guide_driver(spec: str):
    """A guide from a spec (``centre``, ``racing``, ``noisy:0.2:0`` ...)."""
    return guide_from_spec(spec)


def kind_of(driver, spec: str) -> str:
    """coil / rl / oil / guide for a loaded driver."""
    if spec.lower().startswith("guide:") or spec.lower() == "guide":
        return "guide"
    meta = getattr(driver, "meta", None) or {}
    method = str(meta.get("method", "")).lower()
    if method == "bc" or spec.startswith("bc:") or str(spec).endswith(".skops"):
        return "oil"
    if method == "coil" or _guide_specs(driver):
        return "coil"
    if method in ("ppo", "rl") or meta:
        return "rl"
    return "model"


def load_driver(spec: str) -> DriverChoice:
    """Load ``spec`` (see the module docstring); falls back to the centre guide with a ``note``."""
    text = str(spec).strip()
    low = text.lower()
    if low in HUMAN:
        return human_choice(text)
    short_kind, candidates = SHORT.get(low, (None, [text]))
    errors = []
    for cand in candidates:
        resolved = _resolve_path(cand)
        path = _model_path(resolved)
        if path is not None and not os.path.exists(path):
            errors.append(f"{_model_path(cand)} not found")
            continue
        try:
            driver = _load(resolved)
        except Exception as exc:  # noqa: BLE001 - any load failure becomes an on-screen note
            errors.append(with_subject(cand, exc))
            continue
        return loaded_choice(text, driver, short_kind)
    who = menu_label(text)
    why = "; ".join(errors) or f"cannot load {text}"
    return fallback_choice(text, who, with_subject(text, why) if short_kind is None else why, short_kind)


def loaded_choice(text: str, driver, short_kind: str | None = None) -> DriverChoice:
    _wrap_guides(driver)
    kind = short_kind or kind_of(driver, text)
    if kind == "guide":
        guide = text.split(":", 1)[1] if ":" in text else DEFAULT_GUIDE
        return DriverChoice(text, guide_label(guide), driver, kind="guide", guide=guide,
                            guide_names=_guide_names(driver))
    name = KIND_NAMES.get(kind, "Model")
    if short_kind is None:  # a model file: its kind and its file
        name = f"{name} · {Path(text.split(':', 1)[-1]).stem}"
    return DriverChoice(text, name, driver, kind=kind, guide_names=_guide_names(driver))


def fallback_choice(text: str, who: str, why: str, kind: str | None = None) -> DriverChoice:
    """The centre guide driving in place of ``who``, with a note saying ``why``."""
    key = Path(text.split(":", 1)[-1]).name
    if who not in why and text not in why and not (key and key in why):
        why = f"{who}: {why}"
    return DriverChoice(text, guide_label(DEFAULT_GUIDE), guide_driver(DEFAULT_GUIDE), kind="guide",
                        guide=DEFAULT_GUIDE, note=f"{why}. The centre guide drives instead.",
                        guide_names=[DEFAULT_GUIDE])


def _load(spec: str):
    if spec.startswith("guide:"):
        return guide_driver(spec.split(":", 1)[1])

    return load_policy(spec)


def model_world(choice: DriverChoice):
    """The environment config a loaded model was trained with (None for guides, BC without one, humans)."""
    meta = getattr(choice.driver, "meta", None) or {}
    try:
        return trained_config(meta)  # the one reading of a model's world (checked when the model loaded)
    except ModelFileError:
        return None


def check_fits(choice: DriverChoice, env) -> DriverChoice:
    """``choice`` when its model may drive in ``env``'s world, else the centre-guide fallback saying why."""
    meta = getattr(choice.driver, "meta", None)
    if not meta:
        return choice
    try:
        check_world(meta, env)
    except Exception as exc:  # noqa: BLE001 - a mismatch becomes an on-screen note
        return fallback_choice(choice.spec, choice.label, str(exc))
    return choice


class RecordingGuide:
    """Wraps one of a COIL driver's own guides and keeps the suggestion it returned last.

    The app wraps the guides a loaded COIL model computes its input from, so
    the suggestion drawn is exactly the one the network was fed that step.
    """

    def __init__(self, guide, spec: str) -> None:
        self._guide = guide
        self.spec = spec
        self.last: float | None = None

    def act(self, observation, info) -> float:
        self.last = float(self._guide.act(observation, info))
        return self.last

    def reset(self) -> None:
        self.last = None
        self._guide.reset()

    def __getattr__(self, name):
        return getattr(self._guide, name)


def _guide_specs(driver) -> list[str]:
    layout = getattr(driver, "layout", None)
    return list(getattr(layout, "guides", ()) or ())


def _wrap_guides(driver) -> None:
    """Wrap a COIL driver's guides (see :class:`RecordingGuide`)."""
    specs = _guide_specs(driver)
    guides = getattr(driver, "guides", None)
    if not specs or not isinstance(guides, list) or len(guides) != len(specs):
        return
    driver.guides = [g if isinstance(g, RecordingGuide) else RecordingGuide(g, spec)
                     for g, spec in zip(guides, specs, strict=False)]


def _guide_names(driver) -> list[str]:
    """The guides a driver listens to (a COIL model's layout), else the centre guide."""
    return _guide_specs(driver) or [DEFAULT_GUIDE]


def reported_suggestions(driver) -> list[tuple[str, float]] | None:
    """The suggestions a COIL driver's own guides returned at its last ``act``, or None."""
    guides = getattr(driver, "guides", None)
    if not guides or not isinstance(guides, list) or not isinstance(guides[0], RecordingGuide):
        return None
    if any(g.last is None for g in guides):
        return None
    return [(g.spec, g.last) for g in guides]


def project_relative(path: str | os.PathLike) -> str:
    p = Path(path)
    try:
        return str(p.resolve().relative_to(PROJECT_ROOT))
    except ValueError:
        return str(p)
