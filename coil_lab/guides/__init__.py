"""Guide policies: drivers that work from perception only.

``make_guide("centre")`` builds one by name (keyword arguments go to its
constructor); ``GUIDES`` lists the names. ``guide_from_spec`` reads the short
spec strings used on the command line, in ``load_policy("guide:...")`` and in
model metadata:

=====================  ===========================================================
spec                   guide
=====================  ===========================================================
``centre``             the paper's safety policy: follow the estimated centre path
``racing``             corner-cutting: shorter line through bends, closer to cones
``straights``          the centre guide on straights, straight ahead in corners
``noisy:SIGMA[:SEED]`` centre + N(0, (SIGMA·80°)²) noise, SIGMA in normalised units
``random[:SEED]``      uniform in [-80°, 80°], ignores the observation
``wrong-corners``      the centre guide on straights, its mirror (wrong way) in corners
``tuned:LOOK:GAIN``    the centre guide with lookahead LOOK m and its steering × GAIN
``bc:PATH``            a Behavioral Cloning model (``.skops``) used as a guide
=====================  ===========================================================
"""

from __future__ import annotations

from coil_lab.guides.centre import CentreGuide
from coil_lab.guides.noisy import NoisyGuide
from coil_lab.guides.racing import RacingGuide
from coil_lab.guides.random_guide import RandomGuide
from coil_lab.guides.straights import StraightsGuide
from coil_lab.guides.tuned import from_spec as tuned_from_spec
from coil_lab.guides.wrong_corners import WrongCornersGuide

#: The guide a COIL run, a guided driver and a Behavioral Cloning demonstration use when none is named: the
#: paper's safety policy.
DEFAULT_GUIDE = "centre"

GUIDES = {
    "centre": CentreGuide,
    "racing": RacingGuide,
    "straights": StraightsGuide,
    "noisy": NoisyGuide,
    "random": RandomGuide,
    "wrong-corners": WrongCornersGuide,
}


def make_guide(name: str, **kwargs):
    """A guide by name (see ``GUIDES``); unknown names raise a ValueError listing the known ones."""
    try:
        factory = GUIDES[name]
    except KeyError:
        raise ValueError(f"unknown guide {name!r}; known guides: {', '.join(sorted(GUIDES))}, "
                         "or bc:PATH") from None
    return factory(**kwargs)


# Spec prefixes whose guides other layers load (``bc`` from coil_lab.agents.loading): guides never import
# agents (agents import env, which imports guides); agents registers what it can load instead.
SPEC_LOADERS: dict = {}


def register_spec_loader(prefix: str, loader) -> None:
    """``PREFIX:REST`` guide specs are built by ``loader(REST)`` (how coil_lab.agents adds ``bc:PATH``)."""
    SPEC_LOADERS[prefix] = loader


def _tuned(rest: str):
    return tuned_from_spec(rest)


register_spec_loader("tuned", _tuned)


def guide_from_spec(spec: str):
    """A guide from a spec string (table in the module docstring); errors name the spec and what was expected."""
    text = str(spec).strip()
    name, _, rest = text.partition(":")
    if name == "bc":
        if not rest:
            raise ValueError(f"guide spec {text!r}: expected bc:PATH to a .skops model")
        if name not in SPEC_LOADERS:
            raise ValueError(f"guide spec {text!r}: a Behavioral Cloning guide is loaded by coil_lab.agents "
                             "(import coil_lab.agents first)")
    if name in SPEC_LOADERS:
        return SPEC_LOADERS[name](rest)
    args = [a for a in rest.split(":")] if rest else []
    try:
        if name == "noisy":
            if not 1 <= len(args) <= 2:
                raise ValueError
            sigma = float(args[0])
            seed = int(args[1]) if len(args) > 1 else None
            return NoisyGuide(sigma=sigma, seed=seed, name=text)
        if name == "random":
            if len(args) > 1:
                raise ValueError
            return RandomGuide(seed=int(args[0]) if args else None, name=text)
    except ValueError as exc:
        detail = f" ({exc})" if str(exc) else ""
        raise ValueError(f"guide spec {text!r}: expected noisy:SIGMA[:SEED] or random[:SEED] "
                         f"with numbers{detail}") from None
    if args:
        raise ValueError(f"guide spec {text!r}: guide {name!r} takes no parameters")
    return make_guide(name)


__all__ = ["GUIDES", "CentreGuide", "NoisyGuide", "RacingGuide", "RandomGuide", "StraightsGuide",
           "guide_from_spec", "make_guide", "register_spec_loader"]
