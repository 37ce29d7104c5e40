# `python -m rh8d.virtual`: serve one virtual RH8D as its own process (what `rh8d sim` runs).
"""Run :func:`rh8d.virtual.hand.main`; see ``python -m rh8d.virtual --help``."""

import sys

from rh8d.virtual.hand import main

sys.exit(main())
