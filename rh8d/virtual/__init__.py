# The emulated RH8D product on virtual serial ports, and its physics world.
"""rh8d.virtual: emulated servo bus, main board and FTS3 board on ptys."""

from rh8d.virtual.hand import VirtualHand
from rh8d.virtual.servo_bus import Faults

__all__ = ["Faults", "VirtualHand"]
