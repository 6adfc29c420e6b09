"""The CLI's one error type, in a module of its own so that every subcommand can import it.

It lives in :mod:`coil_lab.errors` (the lowest layer), so the app can raise it too; this is its CLI name.
"""

from coil_lab.errors import UserError

__all__ = ["UserError"]
