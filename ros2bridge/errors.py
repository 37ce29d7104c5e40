"""The bridge's typed error: what a user can get wrong when starting it, said in one line."""

from __future__ import annotations


class BridgeError(RuntimeError):
    """The bridge cannot start (Cyclone DDS missing, a bad ROS_DOMAIN_ID or DDS setup)."""
