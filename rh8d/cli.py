# The `rh8d` subcommands that belong to the rh8d package (filled in by its issue).
"""Subcommands contributed by :mod:`rh8d` to the `rh8d` command."""

from __future__ import annotations

import argparse
from typing import Any


def register(commands: "argparse._SubParsersAction[Any]") -> None:
    """Add this package's subcommands to the `rh8d` parser."""
