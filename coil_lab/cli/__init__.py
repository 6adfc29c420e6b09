"""``python main.py``: one entry point. No arguments opens the desktop demo; subcommands do the rest.

Each subcommand lives in its own module here with a ``register(subparsers)``
function that adds its parser and sets ``func`` (called with the parsed args,
returning an exit code). Add a module name to ``COMMANDS`` to add a subcommand.
"""

from coil_lab.cli.entry import COMMANDS, build_parser, main
from coil_lab.errors import UserError

__all__ = ["COMMANDS", "UserError", "build_parser", "main"]
