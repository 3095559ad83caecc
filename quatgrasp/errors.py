"""Errors the command line turns into a one-line message and exit code 2."""


class InputError(ValueError):
    """Bad user input (a config, sweep file, mesh or option): the message names the field or file."""
