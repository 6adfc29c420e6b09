"""``load_policy(spec)``: every kind of driver, loaded the same way.

Specs:

* ``guide:NAME`` — a hand-written guide (``guide:centre``).
"""

from __future__ import annotations

from coil_lab.agents.policy import Driver


def load_policy(spec: str) -> Driver:
    """A driver ready to use, from a spec string (see the module docstring)."""
    text = str(spec)
    if text.startswith("guide:"):
        from coil_lab.guides import make_guide

        return make_guide(text.split(":", 1)[1])
    raise ValueError(f"cannot load policy {text!r}: expected guide:NAME")
