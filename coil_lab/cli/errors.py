"""The CLI's one error type, in a module of its own so that every subcommand can import it."""


class UserError(Exception):
    """An error the user can fix (bad file, bad value): printed as one line, exit code 2."""
