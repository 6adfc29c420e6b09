"""The one error a user can fix, in the lowest layer: the command line raises it, and so does the app when it
opens a lesson's ``python main.py watch ...`` command (:mod:`coil_lab.app.options`)."""


class UserError(Exception):
    """An error the user can fix (bad file, bad value): printed as one line, exit code 2."""
