# The emulated RH8D product on virtual serial ports, and its physics world.
"""rh8d.virtual: emulated servo bus, main board and FTS3 board on ptys."""
