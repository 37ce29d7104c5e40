# FTS3 fingertip force sensors: sans-IO line codec, units and geometry, device driver.
"""fts3: the FTS3 fingertip force sensor protocol and driver."""
