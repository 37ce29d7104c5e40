"""The live view's one typed error: the foxglove-sdk is missing, or its server cannot start."""

from __future__ import annotations


class ViewerError(RuntimeError):
    """The live view cannot run; the message says what to do."""


#: What a user without the optional extra is told.
INSTALL_HINT = "the live view needs the foxglove-sdk: pip install rh8d-sdk[view]"
