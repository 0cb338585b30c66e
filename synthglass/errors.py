"""Errors a user can act on.

A `UserError` carries one line that says what is wrong and how to fix it. The CLI prints it to
stderr and exits with status 2, without a traceback.
"""


class UserError(Exception):
    """Bad input from the user (arguments, configuration files, data folders)."""


class DataError(UserError):
    """A file of a dataset is missing, unreadable or inconsistent; the message names the file."""
