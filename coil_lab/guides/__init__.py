"""Guide policies: hand-written drivers that work from perception only.

``make_guide("centre")`` builds one by name; ``GUIDES`` lists the names.
"""

from __future__ import annotations

from coil_lab.guides.centre import CentreGuide

GUIDES = {
    "centre": CentreGuide,
}


def make_guide(name: str, **kwargs):
    """A guide by name (see ``GUIDES``); unknown names raise a ValueError listing the known ones."""
    try:
        factory = GUIDES[name]
    except KeyError:
        raise ValueError(f"unknown guide {name!r}; known guides: {', '.join(sorted(GUIDES))}") from None
    return factory(**kwargs)


__all__ = ["GUIDES", "CentreGuide", "make_guide"]
