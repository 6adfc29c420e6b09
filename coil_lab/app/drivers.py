"""Which drivers the app offers, loading them with a clear fallback, and the guide suggestions to draw.

A driver spec is anything :func:`coil_lab.agents.load_policy` accepts, plus
short names the app knows:

========  =====================================================
spec      driver
========  =====================================================
coil      the shipped COIL model (``models/coil.zip``)
ppo, rl   the shipped PPO model without the guide (``models/ppo.zip``)
bc, oil   the shipped Behavioral Cloning model (``models/bc.skops``)
guide     the centre guide; ``guide:NAME`` any guide spec
human     you, at the keyboard (or a gamepad)
========  =====================================================

When a model file is missing (nothing trained or shipped yet) or cannot be
loaded, the centre guide drives instead and the app shows why on screen —
it never refuses to open.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from coil_lab.tracks.library import PROJECT_ROOT

# Short name -> (menu label, candidate specs tried in order).
SHORT = {
    "coil": ("COIL (PPO + guide)", ["models/coil.zip"]),
    "ppo": ("PPO without guide (RL)", ["models/ppo.zip", "models/rl.zip"]),
    "rl": ("PPO without guide (RL)", ["models/ppo.zip", "models/rl.zip"]),
    "bc": ("Behavioral Cloning (OIL)", ["bc:models/bc.skops"]),
    "oil": ("Behavioral Cloning (OIL)", ["bc:models/bc.skops"]),
    "guide": ("Guide: centre", ["guide:centre"]),
}
HUMAN = ("human", "you", "me", "keyboard")

MENU = [
    ("COIL (PPO + guide)", "coil"),
    ("PPO, no guide (RL)", "ppo"),
    ("Behavioral Cloning (OIL)", "bc"),
    ("Guide: centre", "guide:centre"),
    ("Guide: racing", "guide:racing"),
    ("Guide: straights", "guide:straights"),
    ("Guide: noisy (σ 0.2)", "guide:noisy:0.2:0"),
    ("Guide: random", "guide:random:0"),
    ("You (keyboard)", "human"),
]

SHORT_LABELS = {"coil": "COIL", "ppo": "RL (PPO)", "rl": "RL (PPO)", "bc": "OIL (BC)", "oil": "OIL (BC)",
                "guide": "Guide", "human": "You"}


@dataclass
class DriverChoice:
    """A loaded driver: ``driver`` is None for the human; ``note`` says why a fallback was used."""

    spec: str
    label: str
    driver: object | None
    note: str | None = None
    is_human: bool = False
    guide_names: list = field(default_factory=list)


def _resolve_path(spec: str) -> str:
    """A model path relative to the working directory, else to the project root."""
    prefix, sep, rest = spec.partition(":")
    path = rest if sep and prefix in ("bc", "ppo", "coil", "sb3") else spec
    if os.path.exists(path) or not (path.endswith((".zip", ".skops", ".pkl", ".joblib")) or "/" in path):
        return spec
    candidate = PROJECT_ROOT / path
    if candidate.exists():
        return spec.replace(path, str(candidate)) if sep else str(candidate)
    return spec


def _model_path(spec: str) -> str | None:
    prefix, sep, rest = spec.partition(":")
    if sep and prefix in ("bc", "ppo", "coil", "sb3"):
        return rest
    if spec.endswith((".zip", ".skops")):
        return spec
    return None


def guide_driver(spec: str):
    """A guide from a spec (``centre``, ``racing``, ``noisy:0.2:0`` ...)."""
    try:
        from coil_lab.guides import guide_from_spec
    except ImportError:  # an older guides package
        from coil_lab.guides import make_guide

        return make_guide(spec)
    return guide_from_spec(spec)


def load_driver(spec: str) -> DriverChoice:
    """Load ``spec`` (see the module docstring); falls back to the centre guide with a ``note``."""
    text = str(spec).strip()
    low = text.lower()
    if low in HUMAN:
        return DriverChoice(text, "You", None, is_human=True)
    label, candidates = SHORT.get(low, (None, [text]))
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
            errors.append(f"{cand}: {exc}")
            continue
        _wrap_guides(driver)
        name = label or getattr(driver, "name", text)
        if label is None and low.startswith("guide:"):
            name = f"Guide: {text.split(':', 1)[1]}"
        return DriverChoice(text, SHORT_LABELS.get(low, name) if label else name, driver,
                            guide_names=_guide_names(driver))
    fallback = guide_driver("centre")
    why = "; ".join(errors) or f"cannot load {text}"
    who = label or text
    return DriverChoice(text, f"Centre guide (for {SHORT_LABELS.get(low, who)})", fallback,
                        note=f"{who}: {why}. The centre guide drives instead.", guide_names=["centre"])


def _load(spec: str):
    if spec.startswith("guide:"):
        return guide_driver(spec.split(":", 1)[1])
    from coil_lab.agents import load_policy

    return load_policy(spec)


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
    specs = list(getattr(layout, "guides", ()) or ())
    return specs


def _wrap_guides(driver) -> None:
    """Wrap a COIL driver's guides (see :class:`RecordingGuide`)."""
    specs = _guide_specs(driver)
    guides = getattr(driver, "guides", None)
    if not specs or not isinstance(guides, list) or len(guides) != len(specs):
        return
    driver.guides = [g if isinstance(g, RecordingGuide) else RecordingGuide(g, spec)
                     for g, spec in zip(guides, specs)]


def _guide_names(driver) -> list[str]:
    """The guides a driver listens to (a COIL model's layout), else the centre guide."""
    return _guide_specs(driver) or ["centre"]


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
