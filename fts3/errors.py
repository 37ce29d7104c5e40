# The typed errors of the fts3 package, one hierarchy under FTS3Error.
"""Errors are exceptions, never silent zeros: each failure mode has its own type."""

from __future__ import annotations


class FTS3Error(Exception):
    """Anything that went wrong talking to an FTS3 board."""


class FTS3TimeoutError(FTS3Error, TimeoutError):
    """A frame or a command reply did not arrive in the time allowed."""


class StaleStreamError(FTS3Error):
    """The board stopped streaming: no frame for longer than the staleness limit."""


class CommandError(FTS3Error):
    """The board refused a command (its reply was not ``#OK``)."""


class CommandSyntaxError(FTS3Error, ValueError):
    """A command line that is not one of the board's commands with valid arguments."""
